//! The records of an MCAP file, those inside chunks included, read with a
//! bound on every record: mcap's sans-io reader refuses a record longer
//! than [`MAX_RECORD_BYTES`] before it buffers it, so no length a file
//! claims can make the reader allocate beyond the bound.

use mcap::records::Record;
use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};

/// The longest record a session may hold: far above any message (a
/// telemetry record is some 1.5 kB of JSON) or metadata record.
pub const MAX_RECORD_BYTES: usize = 16 * 1024 * 1024;

/// Every record of `buf` in file order, chunks opened.
pub struct Records<'a> {
    buf: &'a [u8],
    reader: LinearReader,
}

impl<'a> Records<'a> {
    pub fn new(buf: &'a [u8]) -> Self {
        Self {
            buf,
            reader: LinearReader::new_with_options(
                LinearReaderOptions::default()
                    .with_emit_chunks(false)
                    .with_record_length_limit(MAX_RECORD_BYTES),
            ),
        }
    }
}

impl Iterator for Records<'_> {
    type Item = mcap::McapResult<Record<'static>>;

    fn next(&mut self) -> Option<Self::Item> {
        while let Some(event) = self.reader.next_event() {
            match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let n = need.min(self.buf.len());
                    self.reader.insert(n).copy_from_slice(&self.buf[..n]);
                    self.reader.notify_read(n);
                    self.buf = &self.buf[n..];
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
