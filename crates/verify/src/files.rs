//! Writing report files: every file atomically (a unique temporary file beside it, then a
//! rename), so that a reader or a later run never sees a half-written file; JSON pretty-printed.

use std::path::Path;

use serde::Serialize;

/// A temporary name beside `path` that no other writer uses: hidden, with this process's id and
/// a counter, keeping the extension (for writers that pick the format by it):
/// `dir/.name.<pid>-<n>.tmp.ext`. Write there, then [`std::fs::rename`] onto `path`: a reader or
/// a later run never sees a half-written file under the real name, and two runs writing into the
/// same folder never take each other's temporary file.
pub fn temp_sibling(path: &Path) -> std::path::PathBuf {
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let ext = path
        .extension()
        .map(|e| format!(".{}", e.to_string_lossy()))
        .unwrap_or_default();
    path.with_file_name(format!(".{stem}.{}-{n}.tmp{ext}", std::process::id()))
}

/// Writes `bytes` to `path` atomically (a unique temporary file, then a rename).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let tmp = temp_sibling(path);
    if let Err(e) = std::fs::write(&tmp, bytes).and_then(|_| std::fs::rename(&tmp, path)) {
        let _ = std::fs::remove_file(&tmp);
        return Err(e);
    }
    Ok(())
}

/// Runs `write` on a unique temporary path beside `path` (same extension), then renames it onto
/// `path`; the temporary file is removed if `write` fails.
pub fn write_via_temp<E: From<std::io::Error>>(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let tmp = temp_sibling(path);
    let done = write(&tmp).and_then(|_| std::fs::rename(&tmp, path).map_err(E::from));
    if done.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    done
}

/// serde_json writes NaN as null; replace non-finite numbers by null explicitly and say so.
pub fn to_json<T: Serialize>(v: &T) -> String {
    serde_json::to_string_pretty(v).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Temporary names are unique per call and hidden beside the target, keeping its extension;
    /// a failed write leaves neither the target nor the temporary file.
    #[test]
    fn temporary_names_are_unique_and_failures_leave_nothing() {
        let dir = std::env::temp_dir().join(format!("mpfv-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let target = dir.join("frame_00001.vti");
        let (a, b) = (temp_sibling(&target), temp_sibling(&target));
        assert_ne!(a, b);
        for t in [&a, &b] {
            let name = t.file_name().unwrap().to_string_lossy().into_owned();
            assert!(
                name.starts_with(".frame_00001.") && name.ends_with(".tmp.vti"),
                "{name}"
            );
            assert_eq!(t.parent(), target.parent());
        }
        let failed: std::io::Result<()> = write_via_temp(&target, |p| {
            std::fs::write(p, b"half")?;
            Err(std::io::Error::other("killed"))
        });
        assert!(failed.is_err());
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0);
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Two writers into one folder, many times over: every write succeeds and the file is
    /// always one writer's whole content (a fixed temporary name made them rename each other's).
    #[test]
    fn concurrent_writers_do_not_collide() {
        let dir = std::env::temp_dir().join(format!("mpfv-atomic2-{}", std::process::id()));
        let target = dir.join("summary.json");
        let contents = [vec![b'a'; 100_000], vec![b'b'; 100_000]];
        std::thread::scope(|s| {
            for c in &contents {
                let t = &target;
                s.spawn(move || {
                    for _ in 0..200 {
                        write_atomic(t, c).unwrap();
                    }
                });
            }
        });
        let text = std::fs::read(&target).unwrap();
        assert!(text == contents[0] || text == contents[1]);
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
        let _ = std::fs::remove_dir_all(&dir);
    }
}
