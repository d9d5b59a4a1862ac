//! The layout of a C3D file checked before the C3D parser sees it.
//!
//! `c3dio` sizes its tables from the header's counts and walks the
//! parameter section by the offsets the file gives, trusting both: a
//! header that counts more frames than the file holds, or a parameter
//! that runs past the section, makes it allocate without bound or index
//! out of range, and this reader's binaries abort on a panic. So the walk
//! is made here first, with every offset and count checked against the
//! bytes there are, in the order `c3dio` 0.8 reads them; a file that passes
//! holds everything the parser will index. What is checked:
//! - the header: the C3D key, the parameter section at block 2, the data
//!   start after it and inside the file, the frame range, at most
//!   [`MAX_MARKERS`] markers, and that the frames it counts fit the data;
//! - every group and parameter record lies inside the parameter section;
//! - `ANALOG:USED` channels, `POINT:FRAMES`, `POINT:LONG_FRAMES` and
//!   `TRIAL:ACTUAL_START_FIELD`/`ACTUAL_END_FIELD`, where present, agree
//!   with the header and the data.

/// The largest C3D file read [bytes]: an hour of 16 analog channels at
/// 4 kHz in float32 is 0.9 GB. Reading one takes about six times its size
/// (the file, the parser's copy of its data and its f64 tables, and the
/// reader's), so this bounds a read near 6 GiB.
pub const MAX_C3D_BYTES: usize = 1 << 30;
/// Markers a frame may hold (the parser keeps a marker's byte offset in a
/// u16: 16 bytes each).
pub const MAX_MARKERS: u16 = 4095;
const BLOCK: usize = 512;
const MAX_GROUP_ID: u8 = 120;
const MAX_EVENTS: i16 = 18;
/// The groups `c3dio` makes where a file has none, in its order.
const REQUIRED_GROUPS: [&str; 8] = [
    "POINT",
    "ANALOG",
    "FORCE_PLATFORM",
    "EVENT",
    "EVENT_CONTEXT",
    "TRIAL",
    "MANUFACTURER",
    "SEG",
];

/// What the checked header says, in the file's own byte order.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layout {
    pub markers: usize,
    pub first_frame: u16,
    pub frames: usize,
    pub analog_per_frame: usize,
    pub analog_per_channel: usize,
    pub float: bool,
    pub data_start: usize,
}

#[derive(Debug, Clone, Copy)]
enum Order {
    Little,
    Big,
}

impl Order {
    fn u16(self, b: &[u8], at: usize) -> Option<u16> {
        let pair = [*b.get(at)?, *b.get(at + 1)?];
        Some(match self {
            Order::Little => u16::from_le_bytes(pair),
            Order::Big => u16::from_be_bytes(pair),
        })
    }
}

/// Checks `bytes` as a C3D file; the error says what does not fit.
pub fn check_layout(bytes: &[u8]) -> Result<Layout, String> {
    let (layout, order) = read_header(bytes)?;
    let per_frame = layout.bytes_per_frame();
    if per_frame == 0 {
        return Err("no markers and no analog samples: the file holds no data".to_owned());
    }
    let data = bytes.len() - layout.data_start;
    if layout.frames * per_frame > data {
        return Err(format!(
            "the header counts {} frames of {per_frame} bytes; the data holds {data} bytes",
            layout.frames
        ));
    }
    let parameters = walk_parameters(&bytes[BLOCK..layout.data_start], order)?;
    parameters.agree_with(&layout)?;
    // The parser reads each event's time and id from the header's 18
    // slots, as many as EVENT:USED (else the header's count) says.
    let word = |at| order.u16(bytes, at).unwrap_or(0);
    let header_events = (word(298) == 0x3039).then(|| word(300) as i16);
    let events = parameters.event_used.or(header_events).unwrap_or(0);
    if !(0..=MAX_EVENTS).contains(&events) {
        return Err(format!(
            "{events} events; the header holds at most {MAX_EVENTS}"
        ));
    }
    Ok(layout)
}

/// The header's counts, each checked on its own, and the byte order.
fn read_header(bytes: &[u8]) -> Result<(Layout, Order), String> {
    if bytes.len() > MAX_C3D_BYTES {
        return Err(format!(
            "{} bytes: a C3D file is read up to {MAX_C3D_BYTES}",
            bytes.len()
        ));
    }
    if bytes.len() < 2 * BLOCK || bytes[1] != 0x50 {
        return Err("no header and parameter block with the C3D key 0x50".to_owned());
    }
    if bytes[0] != 2 {
        return Err(format!(
            "the parameter section starts at block {}; this reader needs block 2",
            bytes[0]
        ));
    }
    let (order, sign_byte) = match bytes[BLOCK + 3] {
        0x54 => (Order::Little, 15),
        // DEC floats have their 16-bit words swapped.
        0x55 => (Order::Little, 13),
        0x56 => (Order::Big, 12),
        other => {
            return Err(format!(
                "unknown processor type {other:#x} (expected 0x54, 0x55 or 0x56)"
            ));
        }
    };
    let word = |at| order.u16(bytes, at).unwrap_or(0);
    let data_block = word(16) as usize;
    let data_start = data_block.saturating_sub(1) * BLOCK;
    if data_block < 3 || data_start > bytes.len() {
        return Err(format!(
            "the data starts at block {data_block}, outside a file of {} blocks",
            bytes.len().div_ceil(BLOCK)
        ));
    }
    let markers = word(2);
    if markers > MAX_MARKERS {
        return Err(format!("{markers} markers; at most {MAX_MARKERS} are read"));
    }
    let (first_frame, last_frame) = (word(6), word(8));
    if last_frame < first_frame {
        return Err(format!(
            "the last frame {last_frame} is before the first {first_frame}"
        ));
    }
    // A negative (or zero) point scale says the data is float32.
    let float = bytes[12..16] == [0; 4] || bytes[sign_byte] & 0x80 != 0;
    let layout = Layout {
        markers: markers as usize,
        first_frame,
        frames: (last_frame - first_frame) as usize + 1,
        analog_per_frame: word(4) as usize,
        analog_per_channel: word(18) as usize,
        float,
        data_start,
    };
    Ok((layout, order))
}

impl Layout {
    fn bytes_per_frame(&self) -> usize {
        let (point, analog) = if self.float { (16, 4) } else { (8, 2) };
        self.markers * point + self.analog_per_frame * analog
    }
}

/// The few parameters that size the parser's tables, as it reads them.
#[derive(Debug, Default)]
struct Sizing {
    analog_used: Option<i64>,
    frames: Option<f64>,
    long_frames: Option<f64>,
    event_used: Option<i16>,
    start_field: Option<[u16; 2]>,
    end_field: Option<[u16; 2]>,
}

impl Sizing {
    fn agree_with(&self, layout: &Layout) -> Result<(), String> {
        if let Some(used) = self.analog_used
            && used > 0
            && used as usize * layout.analog_per_channel != layout.analog_per_frame
        {
            return Err(format!(
                "ANALOG:USED {used} channels × {} samples per frame ≠ the header's {} analog samples per frame",
                layout.analog_per_channel, layout.analog_per_frame
            ));
        }
        for (name, frames) in [
            ("POINT:FRAMES", self.frames),
            ("POINT:LONG_FRAMES", self.long_frames),
        ] {
            if let Some(f) = frames
                && !(0.0..=u32::MAX as f64).contains(&f)
            {
                return Err(format!("{name} = {f} is no frame count"));
            }
        }
        if let (Some(s), Some(e)) = (self.start_field, self.end_field) {
            // As the parser reads them: low word + high word · 65535, in u16.
            // It truncates any count to the data, but an end before the
            // start would wrap.
            let field = |w: [u16; 2]| w[0] as usize + w[1].wrapping_mul(65535) as usize;
            let (start, end) = (field(s), field(e));
            if end < start {
                return Err(format!(
                    "TRIAL:ACTUAL_END_FIELD {end} is before ACTUAL_START_FIELD {start}"
                ));
            }
        }
        Ok(())
    }
}

/// Walks the parameter section `section` (from block 2 to the data) as the
/// parser does, from byte 4, each record's offset to the next counted from
/// its own offset field; every byte a record names must lie inside.
fn walk_parameters(section: &[u8], order: Order) -> Result<Sizing, String> {
    let mut groups: Vec<(i8, String)> = Vec::new();
    let mut records: Vec<(i8, String, i8, &[u8])> = Vec::new();
    let mut index = 4;
    while index + 1 < section.len() {
        let id = section[index + 1] as i8;
        if id == 0 {
            break;
        }
        let (record, next) = read_record(section, index, order)?;
        match record {
            Record::Group(name) => groups.push((-id, name)),
            Record::Parameter { name, kind, data } => records.push((id, name, kind, data)),
        }
        index = next;
    }
    // The parser gives each of its required groups the file lacks the next
    // id after the largest, in this order, and files a parameter of that id
    // under it.
    let mut largest = groups.iter().map(|(g, _)| *g).max().unwrap_or(0);
    for required in REQUIRED_GROUPS {
        if !groups.iter().any(|(_, n)| n == required) {
            largest += 1;
            groups.push((largest, required.to_owned()));
        }
    }
    // Groups may follow their parameters; a later group or parameter of
    // the same id or name replaces an earlier one.
    let mut sizing = Sizing::default();
    for (id, name, kind, data) in records {
        let group = groups
            .iter()
            .rev()
            .find(|(g, _)| *g == id)
            .map(|(_, n)| n.as_str());
        sizing.note(group, &name, kind, data, order);
    }
    Ok(sizing)
}

/// A group or parameter record, named as the parser names them: group
/// names as spelt, parameter names in upper case.
enum Record<'a> {
    Group(String),
    Parameter {
        name: String,
        kind: i8,
        data: &'a [u8],
    },
}

/// The record at `index` of `section` (its group id non-zero), and the
/// index of the next, each of its bytes inside the section.
fn read_record(section: &[u8], index: usize, order: Order) -> Result<(Record<'_>, usize), String> {
    let outside = |what: &str| {
        format!(
            "parameter section: {what} at byte {} runs past its end",
            BLOCK + index
        )
    };
    let id = section[index + 1] as i8;
    let name_length = section[index] as i8;
    // The parser numbers the groups a file lacks after the largest id, in
    // an i8: ids stay below 120 so that the eight it may add fit.
    if name_length == i8::MIN || id.unsigned_abs() >= MAX_GROUP_ID {
        return Err(format!(
            "parameter section: record at byte {} has group id {id} (at most ±{})",
            BLOCK + index,
            MAX_GROUP_ID - 1
        ));
    }
    let mut i = index + 2;
    let name_end = i + name_length.unsigned_abs() as usize;
    let name: String = section
        .get(i..name_end)
        .ok_or_else(|| outside("a name"))?
        .iter()
        .map(|&b| b as char)
        .collect();
    i = name_end;
    let offset = order.u16(section, i).ok_or_else(|| outside("an offset"))?;
    let next = i + offset as usize;
    i += 2;
    if id < 0 {
        skip_description(section, i).ok_or_else(|| outside("a group"))?;
        return Ok((Record::Group(name), next));
    }
    let (Some(&kind), Some(&dimensions)) = (section.get(i), section.get(i + 1)) else {
        return Err(outside("a parameter"));
    };
    i += 2;
    let dims = section
        .get(i..i + dimensions as usize)
        .ok_or_else(|| outside("dimensions"))?;
    // Up to 255 dimensions: the product may overflow, and then the data
    // surely runs past the section.
    let size = dims
        .iter()
        .filter(|&&d| d != 0)
        .try_fold((kind as i8).unsigned_abs() as usize, |n, &d| {
            n.checked_mul(d as usize)
        });
    i += dimensions as usize;
    let data = size
        .and_then(|size| section.get(i..i.checked_add(size)?))
        .ok_or_else(|| outside("parameter data"))?;
    skip_description(section, i + data.len()).ok_or_else(|| outside("a parameter"))?;
    let name = name.to_ascii_uppercase();
    Ok((
        Record::Parameter {
            name,
            kind: kind as i8,
            data,
        },
        next,
    ))
}

/// The byte after the description starting at `i` (a count, then that many
/// bytes), if it lies inside.
fn skip_description(section: &[u8], i: usize) -> Option<usize> {
    let length = *section.get(i)? as usize;
    (i + 1 + length <= section.len()).then_some(i + 1 + length)
}

impl Sizing {
    fn note(&mut self, group: Option<&str>, name: &str, kind: i8, data: &[u8], order: Order) {
        let integers = || -> Vec<u16> {
            data.chunks_exact(2)
                .filter_map(|c| order.u16(c, 0))
                .collect()
        };
        let first = || -> Option<f64> {
            match kind {
                1 => data.first().map(|&b| b as f64),
                2 => integers().first().map(|&v| v as i16 as f64),
                4 => {
                    let b: [u8; 4] = data.get(..4)?.try_into().ok()?;
                    Some(match order {
                        Order::Little => f32::from_le_bytes(b),
                        Order::Big => f32::from_be_bytes(b),
                    } as f64)
                }
                _ => None,
            }
        };
        match (group, name) {
            (Some("ANALOG"), "USED") if kind == 2 => {
                self.analog_used = integers().first().map(|&v| v as i64);
            }
            (Some("POINT"), "FRAMES") => {
                self.frames = first().map(|f| {
                    if kind == 2 {
                        (f as i16) as u16 as f64
                    } else {
                        f
                    }
                });
            }
            (Some("POINT"), "LONG_FRAMES") => self.long_frames = first(),
            (Some("EVENT"), "USED") if kind == 2 => {
                self.event_used = integers().first().map(|&v| v as i16);
            }
            (Some("TRIAL"), "ACTUAL_START_FIELD") if kind == 2 => {
                self.start_field = pair(&integers())
            }
            (Some("TRIAL"), "ACTUAL_END_FIELD") if kind == 2 => self.end_field = pair(&integers()),
            _ => {}
        }
    }
}

fn pair(words: &[u16]) -> Option<[u16; 2]> {
    (words.len() == 2).then(|| [words[0], words[1]])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// ezc3d's file (tests/data/small_c3d.py): 5 frames of 1 marker and 2
    /// channels at 2 samples a frame, float32, Intel order, data at block 4.
    const SMALL: &[u8] = include_bytes!("../tests/data/small.c3d");

    fn with(edit: impl FnOnce(&mut Vec<u8>)) -> Result<Layout, String> {
        let mut bytes = SMALL.to_vec();
        edit(&mut bytes);
        check_layout(&bytes)
    }

    #[test]
    fn a_well_formed_file_passes_with_its_layout() {
        let layout = check_layout(SMALL).unwrap();
        assert_eq!(
            layout,
            Layout {
                markers: 1,
                first_frame: 1,
                frames: 5,
                analog_per_frame: 4,
                analog_per_channel: 2,
                float: true,
                data_start: 1536,
            }
        );
    }

    #[test]
    fn each_count_the_parser_would_trust_is_checked_against_the_bytes() {
        let word =
            |b: &mut Vec<u8>, at: usize, v: u16| b[at..at + 2].copy_from_slice(&v.to_le_bytes());
        type Edit = Box<dyn FnOnce(&mut Vec<u8>)>;
        let cases: Vec<(Edit, &str)> = vec![
            (Box::new(|b| b.truncate(600)), "the C3D key 0x50"),
            (Box::new(|b| b[1] = 0x51), "the C3D key 0x50"),
            (Box::new(|b| b[0] = 3), "starts at block 3"),
            (
                Box::new(|b| b[512 + 3] = 0x99),
                "unknown processor type 0x99",
            ),
            (
                Box::new(move |b| word(b, 16, 9)),
                "the data starts at block 9",
            ),
            (
                Box::new(move |b| word(b, 16, 2)),
                "the data starts at block 2",
            ),
            (Box::new(move |b| word(b, 2, 5000)), "5000 markers"),
            (
                Box::new(move |b| word(b, 8, 0)),
                "the last frame 0 is before the first 1",
            ),
            (
                Box::new(move |b| word(b, 8, 60)),
                "counts 60 frames of 32 bytes; the data holds 512",
            ),
            (
                Box::new(move |b| {
                    word(b, 2, 0);
                    word(b, 4, 0);
                }),
                "holds no data",
            ),
            // ANALOG:USED stays 2 while the header says 3 samples a frame.
            (
                Box::new(move |b| word(b, 4, 3)),
                "ANALOG:USED 2 channels × 2 samples",
            ),
            (
                Box::new(|b| b.truncate(1024 + 16)),
                "the data starts at block 4, outside",
            ),
        ];
        for (edit, want) in cases {
            let e = with(edit).unwrap_err();
            assert!(e.contains(want), "{want}: {e}");
        }
    }

    #[test]
    fn a_record_running_past_the_parameter_section_is_refused() {
        // With the data moved to block 3 the section is one block: a group
        // at its start points to a parameter at section byte 400 whose 200
        // floats run past the section's end.
        let e = with(|b| {
            b[16] = 3;
            b[17] = 0;
            b.truncate(1024 + 512);
            let at = 512 + 400;
            // name length 1, group 1, "X", offset 0, type 4, 1 dimension of 200.
            b[at..at + 8].copy_from_slice(&[1, 1, b'X', 0, 0, 4, 1, 200]);
            // A group before it points there: its offset field is at
            // section byte 7, and 7 + 393 = 400.
            b[512 + 4..512 + 400].fill(0);
            b[512 + 4..512 + 12].copy_from_slice(&[1, 0xff, b'G', 0x89, 0x01, 0, 0, 0]);
        })
        .unwrap_err();
        assert!(
            e.contains("parameter data at byte 912 runs past its end"),
            "{e}"
        );
    }
}
