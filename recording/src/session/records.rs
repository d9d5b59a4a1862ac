//! The records of an MCAP file, those inside chunks included, read with a
//! bound on every record: mcap's sans-io reader refuses a record longer
//! than [`MAX_RECORD_BYTES`] before it buffers it, so no length a file
//! claims can make the reader allocate beyond the bound. The file is read
//! as the reader asks for it, never whole.

use std::io::Read;

use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

/// The longest record a session may hold: far above any message (a
/// telemetry record is some 1.5 kB of JSON) or metadata record.
pub const MAX_RECORD_BYTES: usize = 16 * 1024 * 1024;

/// Every record of `source` in file order, chunks opened.
pub struct Records<R: Read> {
    source: R,
    reader: LinearReader,
}

impl<R: Read> Records<R> {
    pub fn new(source: R) -> Self {
        Self {
            source,
            reader: LinearReader::new_with_options(
                LinearReaderOptions::default()
                    .with_emit_chunks(false)
                    .with_record_length_limit(MAX_RECORD_BYTES),
            ),
        }
    }
}

impl<R: Read> Iterator for Records<R> {
    type Item = mcap::McapResult<Record<'static>>;

    fn next(&mut self) -> Option<Self::Item> {
        while let Some(event) = self.reader.next_event() {
            match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    // The hint is bounded by the record limit.
                    let buf = self.reader.insert(need);
                    match read_up_to(&mut self.source, buf) {
                        Ok(n) => self.reader.notify_read(n),
                        Err(e) => return Some(Err(mcap::McapError::Io(e))),
                    }
                }
                Ok(LinearReadEvent::Record { data, opcode }) => {
                    return Some(mcap::parse_record(opcode, data).map(Record::into_owned));
                }
                Err(e) => return Some(Err(e)),
            }
        }
        None
    }
}

/// Fills as much of `buf` as `source` has, retrying interrupted reads;
/// fewer bytes than asked only at the end of the file.
fn read_up_to(source: &mut impl Read, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut filled = 0;
    while filled < buf.len() {
        match source.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(filled)
}
