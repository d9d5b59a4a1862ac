//! Shared-memory segments that a killed process left empty.
//!
//! iceoryx2 creates a segment in two steps: `shm_open`, then `ftruncate` to
//! its size. A process killed between the two leaves a segment of zero
//! bytes, and iceoryx2 0.10.0 waits for such a segment to grow without any
//! time limit (`posix_shared_memory` `open_impl`, its `MappingSizeIsZero`
//! branch). The next node that cleans up after the dead one hangs there for
//! ever, deaf to SIGINT: tendond or plant-sim at start-up (node creation
//! cleans up dead nodes), a test's cleaner. A segment that stays empty for
//! longer than [`EMPTY_SEGMENT_GRACE`] has no living creator, since
//! `ftruncate` follows `shm_open` within microseconds; such segments are
//! removed before a node is created, and the cleanup then finds the
//! segment gone, which it handles.

use std::os::unix::fs::MetadataExt;
use std::time::{Duration, Instant, SystemTime};

/// How long a segment may stay empty before it counts as abandoned. It is
/// iceoryx2's own limit for a service that is still being created.
pub const EMPTY_SEGMENT_GRACE: Duration = Duration::from_millis(500);

const SHM_DIR: &str = "/dev/shm";
const POLL: Duration = Duration::from_millis(10);

/// Removes this uid's empty segments whose names start with `prefix` once
/// each has been empty for `grace`: at once if its timestamp is that old,
/// else after watching it stay empty that long (a creator that is alive
/// sizes it first, and it is kept). Waits at most `grace`. Returns the names
/// removed.
pub fn remove_empty_segments(prefix: &str, grace: Duration) -> Vec<String> {
    let Ok(uid) = crate::peer::own_uid() else {
        return Vec::new();
    };
    let mut removed = Vec::new();
    let watch_from = Instant::now();
    loop {
        let watched_for_the_grace = watch_from.elapsed() >= grace;
        let mut any_young = false;
        for (name, age) in empty_segments(prefix, uid) {
            if age >= grace || watched_for_the_grace {
                if std::fs::remove_file(format!("{SHM_DIR}/{name}")).is_ok() {
                    removed.push(name);
                }
            } else {
                any_young = true;
            }
        }
        if !any_young {
            return removed;
        }
        std::thread::sleep(POLL);
    }
}

/// Names and ages of the empty regular files of `uid` in /dev/shm whose
/// names start with `prefix`. The age is taken from the last status change,
/// which creation and every resize set; a clock set back reads as age zero.
fn empty_segments(prefix: &str, uid: u32) -> Vec<(String, Duration)> {
    let Ok(entries) = std::fs::read_dir(SHM_DIR) else {
        return Vec::new();
    };
    let now = SystemTime::now();
    entries
        .filter_map(Result::ok)
        .filter_map(|entry| {
            let name = entry.file_name().into_string().ok()?;
            if !name.starts_with(prefix) {
                return None;
            }
            let meta = std::fs::symlink_metadata(entry.path()).ok()?;
            if !meta.file_type().is_file() || meta.len() != 0 || meta.uid() != uid {
                return None;
            }
            let changed = SystemTime::UNIX_EPOCH
                + Duration::new(
                    u64::try_from(meta.ctime()).unwrap_or(0),
                    u32::try_from(meta.ctime_nsec()).unwrap_or(0),
                );
            let age = now.duration_since(changed).unwrap_or(Duration::ZERO);
            Some((name, age))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn prefix(tag: &str) -> String {
        format!("iox2_orphan{tag}{}_", std::process::id())
    }

    fn make(name: &str, bytes: usize) {
        std::fs::write(format!("{SHM_DIR}/{name}"), vec![0u8; bytes]).unwrap();
    }

    fn exists(name: &str) -> bool {
        std::path::Path::new(&format!("{SHM_DIR}/{name}")).exists()
    }

    #[test]
    fn an_empty_segment_that_stays_empty_is_removed_and_nothing_else() {
        let p = prefix("a");
        let other = prefix("b");
        make(&format!("{p}x.connection"), 0);
        make(&format!("{p}y.dynamic"), 64);
        make(&format!("{other}z.connection"), 0);
        let started = Instant::now();
        let removed = remove_empty_segments(&p, Duration::from_millis(100));
        let waited = started.elapsed();
        assert_eq!(removed, vec![format!("{p}x.connection")]);
        assert!(!exists(&format!("{p}x.connection")));
        assert!(exists(&format!("{p}y.dynamic")), "a sized segment is kept");
        assert!(
            exists(&format!("{other}z.connection")),
            "another prefix is kept"
        );
        // Just created, so it was watched for the grace before it went.
        assert!(waited >= Duration::from_millis(100), "{waited:?}");
        assert!(waited < Duration::from_secs(5), "{waited:?}");
        for name in [format!("{p}y.dynamic"), format!("{other}z.connection")] {
            let _ = std::fs::remove_file(format!("{SHM_DIR}/{name}"));
        }
    }

    #[test]
    fn a_segment_its_creator_sizes_within_the_grace_is_kept() {
        let p = prefix("c");
        let name = format!("{p}x.data");
        make(&name, 0);
        let sizer = {
            let name = name.clone();
            std::thread::spawn(move || {
                std::thread::sleep(Duration::from_millis(50));
                make(&name, 128);
            })
        };
        let removed = remove_empty_segments(&p, Duration::from_millis(400));
        sizer.join().unwrap();
        assert!(removed.is_empty(), "{removed:?}");
        assert!(exists(&name));
        let _ = std::fs::remove_file(format!("{SHM_DIR}/{name}"));
    }

    #[test]
    fn with_no_grace_every_empty_segment_goes_at_once() {
        let p = prefix("d");
        make(&format!("{p}x.event_mgmt"), 0);
        let started = Instant::now();
        assert_eq!(remove_empty_segments(&p, Duration::ZERO).len(), 1);
        assert!(started.elapsed() < Duration::from_millis(100));
    }
}
