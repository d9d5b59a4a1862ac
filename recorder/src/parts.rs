//! The files of one recording: the one being written, its successors when
//! the recording rolls (`--split-s`), and the bytes of those finished.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use recording::session::{SESSION_METADATA, SUMMARY_METADATA, SessionWriter, WriteOptions};

use crate::sink::{CountedFile, part_path};

/// The file being written.
pub struct Part {
    pub writer: SessionWriter<CountedFile>,
    pub path: PathBuf,
    pub started_ns: u64,
    size: Arc<AtomicU64>,
}

impl Part {
    /// Creates file `index` of the recording to `out` (`None`: one file)
    /// and writes the session's metadata into it.
    pub fn create(
        out: &Path,
        index: Option<u32>,
        session: &BTreeMap<String, String>,
        now_ns: u64,
    ) -> Result<Self, String> {
        let path = part_path(out, index);
        let file = CountedFile::create(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let size = file.gauge();
        let library = format!("tendon-record {}", env!("CARGO_PKG_VERSION"));
        let mut writer = SessionWriter::new(file, &library, WriteOptions::default())
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let mut meta = session.clone();
        if let Some(i) = index {
            meta.insert("file_index".into(), i.to_string());
        }
        writer
            .metadata(SESSION_METADATA, meta)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        Ok(Self {
            writer,
            path,
            started_ns: now_ns,
            size,
        })
    }

    /// Bytes in the file so far (the chunk being filled is not yet among them).
    pub fn size(&self) -> u64 {
        self.size.load(Ordering::Relaxed)
    }

    /// Writes the summary record and the file's index and footer.
    pub fn finish(mut self, summary: BTreeMap<String, String>) -> Result<u64, String> {
        let path = self.path.display().to_string();
        self.writer
            .metadata(SUMMARY_METADATA, summary)
            .map_err(|e| format!("{path}: {e}"))?;
        let file = self.writer.finish().map_err(|e| format!("{path}: {e}"))?;
        Ok(file.size())
    }
}
