//! What can be wrong with a weights file, and its diagnostic: which file, which entry, how to fix it.

use crate::diag::Diag;

/// The diagnostic code of every weights-file error.
pub const CODE: &str = "rnnc::weights";

/// What is wrong inside one `.npy` array (a plain `.npy` file or an entry of a `.npz`).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum NpyError {
    /// Fewer bytes than the part being read needs.
    #[error("it ends inside {0}")]
    Truncated(&'static str),
    /// The first six bytes are not `\x93NUMPY`.
    #[error("it does not start with the .npy magic bytes `\\x93NUMPY`")]
    Magic,
    /// A format version this reader does not know.
    #[error("it is .npy format version {0}.{1}; versions 1.0, 2.0 and 3.0 are read")]
    Version(u8, u8),
    /// The header dict cannot be read.
    #[error("its header `{header}` cannot be read: {why}")]
    Header {
        /// The header text (cut when long).
        header: String,
        /// What is wrong with it.
        why: String,
    },
    /// An element type other than the numbers read.
    #[error("its dtype is `{0}`; float64, float32, float16, int64, int32, int16, int8, uint8 and bool are read")]
    Dtype(String),
    /// A big-endian element type.
    #[error("its dtype `{0}` is big-endian")]
    BigEndian(String),
    /// The shape's element count overflows.
    #[error("its shape {0:?} has too many elements")]
    Shape(Vec<usize>),
    /// The data are not as long as shape and dtype say.
    #[error("its shape {shape:?} of `{dtype}` needs {expected} data bytes, but {found} follow the header")]
    Size {
        /// The shape.
        shape: Vec<usize>,
        /// The dtype.
        dtype: String,
        /// Bytes needed.
        expected: usize,
        /// Bytes present.
        found: usize,
    },
}

/// Why a weights file cannot be read.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum WeightsError {
    /// The file cannot be opened or read.
    #[error("cannot read the weights file `{file}`: {why}")]
    Io {
        /// The file.
        file: String,
        /// The system's reason.
        why: String,
    },
    /// Neither its name nor its first bytes say npz, npy or safetensors.
    #[error("`{file}` is not a weights file: it is not a .npz, .npy or .safetensors file")]
    Format {
        /// The file.
        file: String,
    },
    /// A `.npz` that is not a readable zip archive.
    #[error("`{file}` is not a readable .npz (zip) archive: {why}")]
    Zip {
        /// The file.
        file: String,
        /// The zip reader's reason.
        why: String,
    },
    /// An entry of a `.npz` that cannot be taken out (encrypted, an unknown compression, damaged).
    #[error("`{file}`: entry `{entry}` cannot be unpacked: {why}")]
    Entry {
        /// The file.
        file: String,
        /// The entry.
        entry: String,
        /// The zip reader's reason.
        why: String,
    },
    /// An array that cannot be read.
    #[error("`{file}`: the array `{entry}` is not a valid .npy array: {error}")]
    Npy {
        /// The file.
        file: String,
        /// The entry (array name).
        entry: String,
        /// What is wrong.
        error: NpyError,
    },
    /// A `.safetensors` file whose header cannot be read.
    #[error("`{file}` is not a valid .safetensors file: {why}")]
    Safetensors {
        /// The file.
        file: String,
        /// The reader's reason.
        why: String,
    },
    /// A tensor of a `.safetensors` file with an element type that is not read.
    #[error(
        "`{file}`: tensor `{entry}` has dtype {dtype}; F64, F32, F16, BF16, I64, I32, I16, I8, U8 and BOOL are read"
    )]
    SafetensorsDtype {
        /// The file.
        file: String,
        /// The tensor.
        entry: String,
        /// Its dtype.
        dtype: String,
    },
    /// A file with no arrays in it.
    #[error("`{file}` holds no arrays")]
    Empty {
        /// The file.
        file: String,
    },
}

impl WeightsError {
    /// How to fix it.
    fn help(&self) -> String {
        match self {
            WeightsError::Io { .. } => "check the path; it is relative to the current directory (or, in a spec, to the spec's directory)".into(),
            WeightsError::Format { .. } => {
                "save the weights with `numpy.savez(\"w.npz\", **{\"lstm/kernel\": k, ...})`, `numpy.save`, or safetensors' `save_file`".into()
            }
            WeightsError::Zip { .. } | WeightsError::Entry { .. } => {
                "the file is damaged or cut short: write it again with `numpy.savez` or `numpy.savez_compressed` (unencrypted)".into()
            }
            WeightsError::Npy { error, .. } => match error {
                NpyError::Dtype(_) => "convert the array to float64 before saving it: `a.astype(\"<f8\")`".into(),
                NpyError::BigEndian(_) => "save it little-endian: `a.astype(\"<f8\")`".into(),
                _ => "the array is damaged or cut short: write the file again with numpy".into(),
            },
            WeightsError::Safetensors { .. } => "the file is damaged or cut short: write it again with safetensors' `save_file`".into(),
            WeightsError::SafetensorsDtype { .. } => "convert the tensor to float64 or float32 before saving it".into(),
            WeightsError::Empty { .. } => "save at least one array in it, named after a param array of the circuit (`lstm/kernel`)".into(),
        }
    }

    /// The diagnostic.
    pub fn to_diag(&self) -> Diag {
        Diag::error(CODE, self.to_string()).help(self.help())
    }
}
