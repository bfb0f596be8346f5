//! `.npz` files: a zip of `.npy` arrays (stored or deflated), as `numpy.savez` and
//! `numpy.savez_compressed` write them; and the writer of `trained.npz`.

use super::error::WeightsError;
use super::{Tensor, npy};
use std::io::{Cursor, Read, Write};

/// The largest entry unpacked (a damaged size field, or a zip bomb, is refused before memory runs out).
const MAX_ENTRY: u64 = 1 << 32;

/// The arrays of an `.npz`, in the archive's order, each named after its entry without `.npy`.
pub fn read(bytes: &[u8], file: &str) -> Result<Vec<Tensor>, WeightsError> {
    let zip_err = |e: zip::result::ZipError| WeightsError::Zip { file: file.to_string(), why: e.to_string() };
    let mut archive = zip::ZipArchive::new(Cursor::new(bytes)).map_err(zip_err)?;
    let mut out = Vec::with_capacity(archive.len());
    for i in 0..archive.len() {
        let mut entry = archive.by_index(i).map_err(zip_err)?;
        let path = entry.name().map_err(zip_err)?.to_string();
        if entry.is_dir() {
            continue;
        }
        let name = path.strip_suffix(".npy").unwrap_or(&path).to_string();
        let fail = |why: String| WeightsError::Entry { file: file.to_string(), entry: path.clone(), why };
        if entry.size() > MAX_ENTRY {
            return Err(fail(format!("it unpacks to {} bytes, more than the 4 GiB read", entry.size())));
        }
        let mut data = Vec::with_capacity(entry.size().min(1 << 26) as usize);
        (&mut entry).take(MAX_ENTRY + 1).read_to_end(&mut data).map_err(|e| fail(e.to_string()))?;
        let (shape, data) = npy::read(&data).map_err(|error| WeightsError::Npy {
            file: file.to_string(),
            entry: name.clone(),
            error,
        })?;
        out.push(Tensor { name, shape, data });
    }
    Ok(out)
}

/// An `.npz` of `tensors` (each `<f8`, C order, a stored entry `NAME.npy`) that `numpy.load` reads.
pub fn write(tensors: &[Tensor]) -> Result<Vec<u8>, String> {
    let mut z = zip::ZipWriter::new(Cursor::new(Vec::new()));
    let opts = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Stored)
        .large_file(tensors.iter().any(|t| t.data.len() * 8 > u32::MAX as usize / 2));
    for t in tensors {
        z.start_file(format!("{}.npy", t.name), opts).map_err(|e| e.to_string())?;
        z.write_all(&npy::write(&t.shape, &t.data)).map_err(|e| e.to_string())?;
    }
    Ok(z.finish().map_err(|e| e.to_string())?.into_inner())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(name: &str, shape: &[usize], data: &[f64]) -> Tensor {
        Tensor { name: name.into(), shape: shape.to_vec(), data: data.to_vec() }
    }

    /// An npz whose entries are deflated, as `numpy.savez_compressed` writes it.
    fn deflated(entries: &[(&str, Vec<u8>)]) -> Vec<u8> {
        let mut z = zip::ZipWriter::new(Cursor::new(Vec::new()));
        let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
        for (name, bytes) in entries {
            z.start_file(*name, opts).unwrap();
            z.write_all(bytes).unwrap();
        }
        z.finish().unwrap().into_inner()
    }

    #[test]
    fn written_npz_reads_back_in_order() {
        let ts = vec![
            t("lstm/kernel", &[2, 3], &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]),
            t("b", &[1], &[-0.25]),
            t("s", &[], &[7.0]),
        ];
        let bytes = write(&ts).unwrap();
        assert_eq!(read(&bytes, "w.npz").unwrap(), ts);
    }

    #[test]
    fn deflated_entries_read() {
        let bytes = deflated(&[("z.npy", npy::write(&[3], &[1.0, 2.0, 3.0])), ("a.npy", npy::write(&[1], &[9.0]))]);
        let ts = read(&bytes, "w.npz").unwrap();
        assert_eq!(ts, vec![t("z", &[3], &[1.0, 2.0, 3.0]), t("a", &[1], &[9.0])]);
    }

    #[test]
    fn a_bad_entry_names_the_file_and_the_entry() {
        let bytes =
            deflated(&[("ok.npy", npy::write(&[1], &[1.0])), ("bad.npy", b"\x93NUMPY\x01\x00garbage".to_vec())]);
        match read(&bytes, "w.npz") {
            Err(WeightsError::Npy { file, entry, .. }) => assert_eq!((file.as_str(), entry.as_str()), ("w.npz", "bad")),
            other => panic!("{other:?}"),
        }
        assert!(matches!(read(b"not a zip at all", "w.npz"), Err(WeightsError::Zip { .. })));
    }

    #[test]
    fn truncated_and_garbled_archives_are_errors_not_panics() {
        let good = write(&[t("a/b", &[2, 2], &[1.0, 2.0, 3.0, 4.0]), t("c", &[3], &[5.0, 6.0, 7.0])]).unwrap();
        for cut in 0..good.len() {
            assert!(read(&good[..cut], "w.npz").is_err(), "cut at {cut}");
        }
        let comp = deflated(&[("a.npy", npy::write(&[4], &[1.0, 2.0, 3.0, 4.0]))]);
        for bytes in [&good, &comp] {
            for i in 0..bytes.len() {
                for v in [0u8, 0xff, 0x7f] {
                    let mut bad = bytes.clone();
                    bad[i] = v;
                    let _ = read(&bad, "w.npz");
                }
            }
        }
    }
}
