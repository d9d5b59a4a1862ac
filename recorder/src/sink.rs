//! Where a recording goes: a file whose size is counted as it is written,
//! the names of rolling files, and the free space left on their disk.

use std::fs::File;
use std::io::{Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// A file that knows its size: the furthest byte written, readable through
/// [`CountedFile::gauge`] while a writer owns the file.
pub struct CountedFile {
    file: File,
    position: u64,
    size: Arc<AtomicU64>,
}

impl CountedFile {
    /// Creates (or truncates) `path`.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        Ok(Self {
            file: File::create(path)?,
            position: 0,
            size: Arc::new(AtomicU64::new(0)),
        })
    }

    /// The file's size, shared.
    pub fn gauge(&self) -> Arc<AtomicU64> {
        Arc::clone(&self.size)
    }

    /// Bytes in the file so far.
    pub fn size(&self) -> u64 {
        self.size.load(Ordering::Relaxed)
    }
}

impl Write for CountedFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.file.write(buf)?;
        self.position += n as u64;
        self.size.fetch_max(self.position, Ordering::Relaxed);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

impl Seek for CountedFile {
    fn seek(&mut self, to: SeekFrom) -> std::io::Result<u64> {
        self.position = self.file.seek(to)?;
        Ok(self.position)
    }
}

/// The path of file `index` of a recording to `out`: `out` itself when the
/// recording is one file, else `stem-0001.mcap`, `stem-0002.mcap`, … beside it.
pub fn part_path(out: &Path, index: Option<u32>) -> PathBuf {
    let Some(index) = index else {
        return out.to_path_buf();
    };
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "session".to_owned());
    out.with_file_name(format!("{stem}-{index:04}.mcap"))
}

/// The index after the highest `stem-NNNN.mcap` already beside `out` (1
/// when there is none): a restarted recorder goes on, never over a file.
pub fn next_part_index(out: &Path) -> u32 {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "session".to_owned());
    let dir = match out.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let prefix = format!("{stem}-");
    let highest = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            name.strip_prefix(&prefix)?
                .strip_suffix(".mcap")?
                .parse::<u32>()
                .ok()
        })
        .max()
        .unwrap_or(0);
    highest.saturating_add(1)
}

/// Bytes free for an unprivileged writer on the file system of `path`.
pub fn free_bytes(path: &Path) -> std::io::Result<u64> {
    use std::os::unix::ffi::OsStrExt;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let c_path = std::ffi::CString::new(dir.as_os_str().as_bytes())
        .map_err(|_| std::io::Error::other("the path contains a NUL byte"))?;
    // SAFETY: statvfs fills the zeroed struct from a valid C string.
    let (rc, s) = unsafe {
        let mut s: libc::statvfs = std::mem::zeroed();
        (libc::statvfs(c_path.as_ptr(), &mut s), s)
    };
    if rc != 0 {
        return Err(std::io::Error::last_os_error());
    }
    Ok(s.f_bavail.saturating_mul(s.f_frsize))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rolling_files_are_numbered_beside_the_named_one() {
        let out = Path::new("/data/s1/session.mcap");
        assert_eq!(part_path(out, None), out);
        assert_eq!(
            part_path(out, Some(3)),
            Path::new("/data/s1/session-0003.mcap")
        );
    }

    #[test]
    fn rolling_files_go_on_after_those_already_there() {
        let dir = std::env::temp_dir().join(format!("tendon-record-parts-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("session.mcap");
        assert_eq!(next_part_index(&out), 1);
        for name in [
            "session-0001.mcap",
            "session-0007.mcap",
            "other-0009.mcap",
            "session-x.mcap",
        ] {
            std::fs::write(dir.join(name), b"").unwrap();
        }
        assert_eq!(next_part_index(&out), 8);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_file_counts_what_it_holds_across_seeks() {
        let dir = std::env::temp_dir().join(format!("tendon-record-sink-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut f = CountedFile::create(&dir.join("a.mcap")).unwrap();
        f.write_all(&[0; 100]).unwrap();
        f.seek(SeekFrom::Start(10)).unwrap();
        f.write_all(&[1; 5]).unwrap();
        assert_eq!(f.size(), 100);
        assert!(free_bytes(&dir.join("a.mcap")).unwrap() > 0);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
