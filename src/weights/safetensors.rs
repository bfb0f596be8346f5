//! `.safetensors` files (an 8-byte header length, a JSON header, the data), through the
//! `safetensors` crate's checked header reader; tensors in the order of their data.

use super::error::WeightsError;
use super::{Tensor, npy};
use ::safetensors::{Dtype, SafeTensors};

/// The tensors of a `.safetensors` file, in the order their data lie in it.
pub fn read(bytes: &[u8], file: &str) -> Result<Vec<Tensor>, WeightsError> {
    let bad = |why: String| WeightsError::Safetensors { file: file.to_string(), why };
    let (n, meta) = SafeTensors::read_metadata(bytes).map_err(|e| bad(e.to_string()))?;
    let data = 8usize
        .checked_add(n)
        .and_then(|start| bytes.get(start..))
        .ok_or_else(|| bad("the header runs past the end".into()))?;
    let mut out = Vec::new();
    for name in meta.offset_keys() {
        let Some(info) = meta.info(&name) else { continue };
        let (a, b) = info.data_offsets;
        let raw = data.get(a..b).ok_or_else(|| bad(format!("tensor `{name}`'s data lie past the end")))?;
        let (size, value): (usize, fn(&[u8]) -> f64) = match info.dtype {
            Dtype::F64 => (8, |b| f64::from_le_bytes(b.try_into().unwrap_or([0; 8]))),
            Dtype::F32 => (4, |b| f64::from(f32::from_le_bytes(b.try_into().unwrap_or([0; 4])))),
            Dtype::F16 => (2, |b| npy::f16_to_f64(u16::from_le_bytes(b.try_into().unwrap_or([0; 2])))),
            Dtype::BF16 => {
                (2, |b| f64::from(f32::from_bits(u32::from(u16::from_le_bytes(b.try_into().unwrap_or([0; 2]))) << 16)))
            }
            Dtype::I64 => (8, |b| i64::from_le_bytes(b.try_into().unwrap_or([0; 8])) as f64),
            Dtype::I32 => (4, |b| f64::from(i32::from_le_bytes(b.try_into().unwrap_or([0; 4])))),
            Dtype::I16 => (2, |b| f64::from(i16::from_le_bytes(b.try_into().unwrap_or([0; 2])))),
            Dtype::I8 => (1, |b| f64::from(b[0] as i8)),
            Dtype::U8 => (1, |b| f64::from(b[0])),
            Dtype::BOOL => (1, |b| f64::from(u8::from(b[0] != 0))),
            other => {
                return Err(WeightsError::SafetensorsDtype {
                    file: file.to_string(),
                    entry: name,
                    dtype: format!("{other:?}"),
                });
            }
        };
        let count = info.shape.iter().try_fold(1usize, |a, &d| a.checked_mul(d));
        if count.and_then(|c| c.checked_mul(size)) != Some(raw.len()) {
            return Err(bad(format!("tensor `{name}` has shape {:?} but {} data bytes", info.shape, raw.len())));
        }
        let values = raw.chunks_exact(size).map(value).collect();
        out.push(Tensor { name, shape: info.shape.clone(), data: values });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ::safetensors::tensor::TensorView;

    fn file(entries: &[(&str, Dtype, Vec<usize>, Vec<u8>)]) -> Vec<u8> {
        let views: Vec<(String, TensorView)> =
            entries.iter().map(|(n, d, s, b)| (n.to_string(), TensorView::new(*d, s.clone(), b).unwrap())).collect();
        ::safetensors::serialize(views, None).unwrap()
    }

    #[test]
    fn f64_f32_f16_and_bf16_read_in_data_order() {
        let f64s: Vec<u8> = [1.0f64, 2.0, 3.0, 4.0].iter().flat_map(|v| v.to_le_bytes()).collect();
        let f32s: Vec<u8> = [0.5f32, -1.5].iter().flat_map(|v| v.to_le_bytes()).collect();
        let f16s: Vec<u8> = [0x3c00u16].iter().flat_map(|v| v.to_le_bytes()).collect();
        let bf16s: Vec<u8> = [0x4040u16].iter().flat_map(|v| v.to_le_bytes()).collect();
        let bytes = file(&[
            ("lstm/kernel", Dtype::F64, vec![2, 2], f64s),
            ("b", Dtype::F32, vec![2], f32s),
            ("h", Dtype::F16, vec![1], f16s),
            ("g", Dtype::BF16, vec![], bf16s),
        ]);
        let ts = read(&bytes, "w.safetensors").unwrap();
        let got: Vec<(&str, &[usize], &[f64])> =
            ts.iter().map(|t| (t.name.as_str(), t.shape.as_slice(), t.data.as_slice())).collect();
        // serialize orders the data by dtype alignment, then name; the reader follows the data.
        let mut names: Vec<&str> = got.iter().map(|g| g.0).collect();
        names.sort_unstable();
        assert_eq!(names, ["b", "g", "h", "lstm/kernel"]);
        for (n, s, d) in got {
            match n {
                "lstm/kernel" => assert_eq!((s, d), (&[2usize, 2][..], &[1.0, 2.0, 3.0, 4.0][..])),
                "b" => assert_eq!(d, [0.5, -1.5]),
                "h" => assert_eq!(d, [1.0]),
                _ => assert_eq!((s, d), (&[][..], &[3.0][..])),
            }
        }
    }

    #[test]
    fn other_dtypes_and_damage_are_errors_not_panics() {
        let c64 = file(&[("z", Dtype::C64, vec![1], vec![0; 8])]);
        assert!(matches!(read(&c64, "w.safetensors"), Err(WeightsError::SafetensorsDtype { .. })));
        let good = file(&[("a", Dtype::F64, vec![3], vec![0; 24]), ("b", Dtype::F32, vec![2], vec![0; 8])]);
        for cut in 0..good.len() {
            assert!(read(&good[..cut], "w.safetensors").is_err(), "cut at {cut}");
        }
        for i in 0..good.len() {
            for v in [0u8, 0xff, b'9', b'"', b'['] {
                let mut bad = good.clone();
                bad[i] = v;
                let _ = read(&bad, "w.safetensors");
            }
        }
    }
}
