//! Output files (`--json`, `--csv`, `--plot`): checked before any work is done, written
//! atomically (a temporary file in the same directory, then a rename), so a bad path fails
//! in milliseconds, an input is never overwritten, and an interrupted run leaves no half
//! file.

use std::path::{Path, PathBuf};

/// Checks that `path` can receive an output: not a directory or a device, not one of the
/// `inputs`, in a directory where a file can be created. The message names the flag.
pub fn check(flag: &str, path: &Path, inputs: &[&Path]) -> Result<(), String> {
    let shown = path.display();
    if path.as_os_str().is_empty() {
        return Err(format!("{flag}: expected a file path, found an empty one"));
    }
    if let Ok(meta) = std::fs::metadata(path) {
        if meta.is_dir() {
            return Err(format!(
                "{flag} {shown}: is a directory; expected a file path"
            ));
        }
        if !meta.is_file() {
            return Err(format!(
                "{flag} {shown}: is not a regular file (a device or a pipe); expected a file path"
            ));
        }
        if let Ok(me) = std::fs::canonicalize(path) {
            for i in inputs {
                if std::fs::canonicalize(i).is_ok_and(|c| c == me) {
                    return Err(format!(
                        "{flag} {shown}: is the input case file; refusing to overwrite it"
                    ));
                }
            }
        }
    }
    // Probe the directory with the same kind of temporary file the write will use.
    let probe = temporary(path);
    std::fs::write(&probe, b"")
        .map_err(|e| format!("{flag} {shown}: cannot create a file there: {e}"))?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// Writes `bytes` to `path` atomically.
pub fn write(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let tmp = temporary(path);
    let result = std::fs::write(&tmp, bytes).and_then(|()| std::fs::rename(&tmp, path));
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(format!("{}: cannot write: {e}", path.display()));
    }
    Ok(())
}

/// `dir/.name.tmp-<pid>` beside `path`.
fn temporary(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map_or_else(|| "output".into(), |n| n.to_string_lossy().into_owned());
    let dir = path.parent().filter(|d| !d.as_os_str().is_empty());
    let tmp = format!(".{name}.tmp-{}", std::process::id());
    match dir {
        Some(d) => d.join(tmp),
        None => PathBuf::from(tmp),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_outputs_are_refused_and_writes_are_whole() {
        let dir = std::env::temp_dir().join(format!("floquet-out-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let input = dir.join("case.toml");
        std::fs::write(&input, "kind = \"linear\"\n").unwrap();
        for (p, needle) in [
            (dir.clone(), "is a directory"),
            (PathBuf::from("/dev/full"), "not a regular file"),
            (PathBuf::from("/proc/x.json"), "cannot create"),
            (input.clone(), "input case file"),
            (dir.join("no/such/dir/x.json"), "cannot create"),
        ] {
            let e = check("--json", &p, &[&input]).unwrap_err();
            assert!(e.contains(needle) && e.starts_with("--json"), "{p:?}: {e}");
        }
        let ok = dir.join("out.json");
        check("--json", &ok, &[&input]).unwrap();
        write(&ok, b"{}\n").unwrap();
        assert_eq!(std::fs::read(&ok).unwrap(), b"{}\n");
        // No temporary file is left behind.
        let left: Vec<_> = std::fs::read_dir(&dir)
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().contains(".tmp-"))
            .collect();
        assert!(left.is_empty());
        let _ = std::fs::remove_dir_all(dir);
    }
}
