//! Files written whole or not at all: a temporary beside the target, synced, then renamed over
//! it, so an interrupted run never leaves a half-written file under the final name. The NP
//! search, the robot runs and the REPL's `:csv`/`:graph`/`:save` use it; the CLI's streaming CSV
//! writer, `cli::output`, does the same for output written row by row.

use std::io::Write;
use std::path::Path;

/// Writes `bytes` to `path` atomically.
pub fn write(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
    let tmp = path.with_file_name(format!(".{name}.tmp{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}
