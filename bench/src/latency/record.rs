//! The cycle record `tendond --record` writes: one row per answered decision
//! tick, with the sample's stamps and the service's own.

use std::collections::HashMap;

/// The stamps of one answered tick (CLOCK_MONOTONIC ns).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cycle {
    pub plant_session: u64,
    pub tick: u64,
    pub tick_mono_ns: u64,
    pub sample_publish_mono_ns: u64,
    pub wake_mono_ns: u64,
    pub command_publish_mono_ns: u64,
    pub solve_time_ns: u64,
    pub triggered: bool,
}

/// Parses the CSV by its header names; rows that do not parse are skipped and counted.
pub fn parse(csv: &str) -> Result<(Vec<Cycle>, usize), String> {
    let mut lines = csv.lines();
    let header: HashMap<&str, usize> = lines
        .next()
        .ok_or("empty record")?
        .split(',')
        .enumerate()
        .map(|(i, name)| (name, i))
        .collect();
    let column = |name: &str| {
        header
            .get(name)
            .copied()
            .ok_or_else(|| format!("the record has no column `{name}`"))
    };
    let cols = [
        column("plant_session")?,
        column("tick")?,
        column("tick_mono_ns")?,
        column("sample_publish_mono_ns")?,
        column("wake_mono_ns")?,
        column("command_publish_mono_ns")?,
        column("solve_time_ns")?,
        column("flags")?,
    ];
    let (mut cycles, mut skipped) = (Vec::new(), 0);
    for line in lines {
        let fields: Vec<&str> = line.split(',').collect();
        let get = |i: usize| fields.get(cols[i]).and_then(|f| f.parse::<u64>().ok());
        match (
            get(0),
            get(1),
            get(2),
            get(3),
            get(4),
            get(5),
            get(6),
            get(7),
        ) {
            (
                Some(s),
                Some(t),
                Some(due),
                Some(publish),
                Some(wake),
                Some(cmd),
                Some(solve),
                Some(flags),
            ) => cycles.push(Cycle {
                plant_session: s,
                tick: t,
                tick_mono_ns: due,
                sample_publish_mono_ns: publish,
                wake_mono_ns: wake,
                command_publish_mono_ns: cmd,
                solve_time_ns: solve,
                triggered: flags & u64::from(protocol::command_flags::TRIGGERED) != 0,
            }),
            _ => skipped += 1,
        }
    }
    Ok((cycles, skipped))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_are_found_by_name_and_bad_rows_are_counted() {
        let csv = "tick,wake_mono_ns,plant_session,tick_mono_ns,sample_publish_mono_ns,solve_time_ns,flags,command_publish_mono_ns\n\
                   4,1100,7,1000,1050,300,1,1500\n\
                   5,oops,7,2000,2050,300,0,2500\n";
        let (cycles, skipped) = parse(csv).unwrap();
        assert_eq!(skipped, 1);
        assert_eq!(
            cycles,
            vec![Cycle {
                plant_session: 7,
                tick: 4,
                tick_mono_ns: 1000,
                sample_publish_mono_ns: 1050,
                wake_mono_ns: 1100,
                command_publish_mono_ns: 1500,
                solve_time_ns: 300,
                triggered: true,
            }]
        );
        assert!(parse("tick,flags\n1,0\n").is_err());
    }
}
