//! Weights files: named f64 tensors read from NumPy (`.npz`, `.npy`) and safetensors files, and
//! bound to a circuit's params (docs/language.md, "Weights files").
//!
//! - [`read`] and [`read_bytes`] give the file's tensors in file order ([`npz`], [`npy`],
//!   [`safetensors`]); every malformed file is a [`WeightsError`] naming the file and the entry.
//! - [`overrides`] ([`bind`]) maps each tensor to a param array (`lstm/kernel` is the circuit's
//!   `lstm.kernel`, its shape exactly the declared one) or a scalar param, as
//!   [`ir::Override`](crate::ir::Override)s that [`Circuit::bind`](crate::ir::Circuit::bind)
//!   applies; [`load`] is reading and binding in one.
//! - [`count`] counts a circuit's params (`rnnc check --info`) and [`trained`] gives its param
//!   arrays as tensors (`rnnc train`'s `trained.npz`), written by [`write_npz`].

pub mod bind;
pub mod count;
pub mod error;
pub mod npy;
pub mod npz;
pub mod safetensors;

pub use bind::{load, overrides, trained};
pub use count::{ParamCount, count};
pub use error::{CODE, NpyError, WeightsError};

use std::path::Path;

/// One named array of a weights file, its elements in row-major order.
#[derive(Clone, Debug, PartialEq)]
pub struct Tensor {
    /// The name in the file (`lstm/kernel`; a `.npz` entry without `.npy`).
    pub name: String,
    /// The extent of every index (empty for a scalar).
    pub shape: Vec<usize>,
    /// The elements, row-major.
    pub data: Vec<f64>,
}

/// The kinds of weights file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// A zip of `.npy` arrays.
    Npz,
    /// One `.npy` array, named after the file's stem.
    Npy,
    /// A safetensors file.
    Safetensors,
}

impl Format {
    /// The format a file's name says, else its first bytes.
    pub fn of(path: &Path, bytes: &[u8]) -> Option<Format> {
        match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("npz") => return Some(Format::Npz),
            Some("npy") => return Some(Format::Npy),
            Some("safetensors") => return Some(Format::Safetensors),
            _ => {}
        }
        if bytes.starts_with(b"PK") {
            Some(Format::Npz)
        } else if bytes.starts_with(b"\x93NUMPY") {
            Some(Format::Npy)
        } else if bytes.get(8) == Some(&b'{') {
            Some(Format::Safetensors)
        } else {
            None
        }
    }
}

/// The tensors of the weights file at `path`, in file order.
pub fn read(path: &Path) -> Result<Vec<Tensor>, WeightsError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| WeightsError::Io { file: file.clone(), why: e.to_string() })?;
    read_bytes(path, &bytes)
}

/// The tensors of a weights file's bytes (`path` names it and, by its extension, its format).
pub fn read_bytes(path: &Path, bytes: &[u8]) -> Result<Vec<Tensor>, WeightsError> {
    let file = path.display().to_string();
    let tensors = match Format::of(path, bytes) {
        Some(Format::Npz) => npz::read(bytes, &file)?,
        Some(Format::Npy) => {
            let name = path.file_stem().map_or("array".into(), |s| s.to_string_lossy().into_owned());
            let (shape, data) = npy::read(bytes).map_err(|error| WeightsError::Npy {
                file: file.clone(),
                entry: name.clone(),
                error,
            })?;
            vec![Tensor { name, shape, data }]
        }
        Some(Format::Safetensors) => safetensors::read(bytes, &file)?,
        None => return Err(WeightsError::Format { file }),
    };
    if tensors.is_empty() {
        return Err(WeightsError::Empty { file });
    }
    Ok(tensors)
}

/// An `.npz` of `tensors` (stored `<f8` entries) that `numpy.load` reads.
pub fn write_npz(tensors: &[Tensor]) -> Result<Vec<u8>, String> {
    npz::write(tensors)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_format_comes_from_the_name_then_the_bytes() {
        let npz = write_npz(&[Tensor { name: "a".into(), shape: vec![1], data: vec![1.0] }]).unwrap();
        assert_eq!(Format::of(Path::new("w.NPZ"), b""), Some(Format::Npz));
        assert_eq!(Format::of(Path::new("w.bin"), &npz), Some(Format::Npz));
        assert_eq!(Format::of(Path::new("w"), &npy::write(&[1], &[1.0])), Some(Format::Npy));
        assert_eq!(Format::of(Path::new("w.txt"), b"hello"), None);
        assert!(matches!(read_bytes(Path::new("w.txt"), b"hello"), Err(WeightsError::Format { .. })));
    }

    #[test]
    fn a_plain_npy_is_named_after_its_stem() {
        let ts = read_bytes(Path::new("dir/kernel.npy"), &npy::write(&[2], &[1.0, 2.0])).unwrap();
        assert_eq!(ts, vec![Tensor { name: "kernel".into(), shape: vec![2], data: vec![1.0, 2.0] }]);
    }

    #[test]
    fn an_empty_archive_and_a_missing_file_are_errors() {
        let empty = write_npz(&[]).unwrap();
        assert!(matches!(read_bytes(Path::new("w.npz"), &empty), Err(WeightsError::Empty { .. })));
        let e = read(Path::new("/nonexistent/w.npz")).unwrap_err();
        assert!(matches!(e, WeightsError::Io { .. }));
        let d = e.to_diag();
        assert!(d.message.contains("/nonexistent/w.npz") && d.help.is_some(), "{d:?}");
    }
}
