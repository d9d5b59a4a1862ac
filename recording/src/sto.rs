//! An OpenSim Storage file (`.sto`, `.mot`), version 1: a header of
//! `key=value` lines (the first may be the table's name) closed by
//! `endheader`, then a line of column labels, `time` first, then one row
//! per time, separated by tabs or spaces. `inDegrees=yes` says the angles
//! are in degrees: no field of the project's is an angle, so it is read and
//! reported, never applied.

use crate::RecordingError;
use crate::series::Series;

/// Lines a header may have before `endheader`.
const MAX_HEADER_LINES: usize = 1000;

/// The Storage text `text` as a table, at most `max_rows` rows.
pub fn parse_storage(text: &str, max_rows: usize) -> Result<Series, RecordingError> {
    let mut lines = text.lines().enumerate();
    let mut in_degrees = None;
    let mut ended = false;
    for (i, line) in lines.by_ref() {
        let line = line.trim();
        if line.eq_ignore_ascii_case("endheader") {
            ended = true;
            break;
        }
        if i >= MAX_HEADER_LINES {
            break;
        }
        if let Some((key, value)) = line.split_once('=')
            && key.trim().eq_ignore_ascii_case("inDegrees")
        {
            in_degrees = Some(value.trim().eq_ignore_ascii_case("yes"));
        }
    }
    if !ended {
        return Err(RecordingError::Storage {
            line: 1,
            reason: "no `endheader` line: not an OpenSim Storage file (version 1)".to_owned(),
        });
    }
    let Some((label_index, labels)) = lines.by_ref().find(|(_, l)| !l.trim().is_empty()) else {
        return Err(RecordingError::Storage {
            line: 1,
            reason: "no column labels after `endheader`".to_owned(),
        });
    };
    let names: Vec<String> = labels.split_whitespace().map(str::to_owned).collect();
    let time = names
        .iter()
        .position(|n| n.eq_ignore_ascii_case("time"))
        .ok_or_else(|| RecordingError::Storage {
            line: label_index + 1,
            reason: "no `time` column".to_owned(),
        })?;
    let mut series = Series::new(names, time);
    series.in_degrees = in_degrees;
    for (i, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        series.push_text_row(i + 1, line.split_whitespace(), max_rows)?;
    }
    series.finish()?;
    Ok(series)
}

#[cfg(test)]
mod tests {
    use super::*;

    const STO: &str = "Achilles\nversion=1\nnRows=3\nnColumns=3\ninDegrees=no\nendheader\n\
        time\tsoleus_length\tsoleus_force\n\
        0.00\t0.36\t1000\n0.01\t0.361\t1010\n0.02\t0.362\t1030\n";

    #[test]
    fn a_storage_file_reads_its_labels_and_rows() {
        let s = parse_storage(STO, 10).unwrap();
        assert_eq!(s.names, ["time", "soleus_length", "soleus_force"]);
        assert_eq!(s.rows(), 3);
        assert_eq!(s.column("soleus_force").unwrap()[2], 1030.0);
        assert_eq!(s.in_degrees, Some(false));
    }

    #[test]
    fn malformed_storage_files_name_their_line() {
        let cases = [
            ("time\n0\n", "no `endheader`"),
            ("endheader\n", "no column labels"),
            ("endheader\nt x\n0 1\n", "line 2: no `time` column"),
            (
                "endheader\ntime x\n0 1\n0.1\n",
                "line 4: 1 fields, the labels have 2",
            ),
            (
                "endheader\ntime x\n0 1\n0.1 z\n",
                "line 4: column `x`: `z` is not a finite number",
            ),
            (
                "endheader\ntime x\n0.1 1\n0.0 1\n",
                "line 4: time 0 s goes back",
            ),
        ];
        for (text, want) in cases {
            let e = parse_storage(text, 10).unwrap_err().to_string();
            assert!(e.contains(want), "{text:?}: {e}");
        }
    }
}
