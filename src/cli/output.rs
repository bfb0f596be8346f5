//! Where results go: stdout, or a file written atomically (a temporary beside it, then a rename),
//! so that an interrupted run never leaves a half-written file under the final name.

use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// A buffered destination for CSV or DOT text.
pub enum Output {
    /// Standard output.
    Stdout(BufWriter<io::Stdout>),
    /// A temporary file to be renamed onto `target` by [`Output::finish`].
    File {
        /// The temporary file.
        writer: BufWriter<File>,
        /// Its path.
        tmp: PathBuf,
        /// The final path.
        target: PathBuf,
    },
}

impl Output {
    /// Opens stdout (`None`) or a temporary file next to `path`.
    pub fn open(path: Option<&Path>) -> io::Result<Output> {
        let Some(path) = path else {
            return Ok(Output::Stdout(BufWriter::with_capacity(1 << 16, io::stdout())));
        };
        let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_else(|| "out".into());
        let tmp = path.with_file_name(format!(".{name}.tmp{}", std::process::id()));
        let file = File::create(&tmp)?;
        Ok(Output::File { writer: BufWriter::with_capacity(1 << 16, file), tmp, target: path.to_path_buf() })
    }

    /// Flushes, syncs and moves the file into place.
    pub fn finish(self) -> io::Result<()> {
        match self {
            Output::Stdout(mut w) => w.flush(),
            Output::File { writer, tmp, target } => {
                let file = writer.into_inner().map_err(|e| e.into_error())?;
                file.sync_all()?;
                std::fs::rename(&tmp, &target)
            }
        }
    }

    /// Removes the temporary file after a failure.
    pub fn abandon(self) {
        if let Output::File { tmp, writer, .. } = self {
            drop(writer);
            let _ = std::fs::remove_file(tmp);
        }
    }
}

impl Write for Output {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        match self {
            Output::Stdout(w) => w.write(buf),
            Output::File { writer, .. } => writer.write(buf),
        }
    }

    fn flush(&mut self) -> io::Result<()> {
        match self {
            Output::Stdout(w) => w.flush(),
            Output::File { writer, .. } => writer.flush(),
        }
    }
}
