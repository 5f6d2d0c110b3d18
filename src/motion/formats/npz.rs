//! NumPy arrays: `.npy` (format 1.0) and `.npz` (a zip of them, stored or deflated), written
//! deterministically (fixed timestamps, no compression) so regenerated files match byte for byte.

use std::collections::BTreeMap;

use super::FormatError;

#[derive(Clone, Debug, PartialEq)]
pub enum Data {
    F32(Vec<f32>),
    F64(Vec<f64>),
    I64(Vec<i64>),
    /// A unicode string array (`<U`), one string per element.
    Str(Vec<String>),
}

#[derive(Clone, Debug, PartialEq)]
pub struct Array {
    pub shape: Vec<usize>,
    pub data: Data,
}

impl Array {
    pub fn f32(shape: Vec<usize>, v: Vec<f32>) -> Array {
        Array { shape, data: Data::F32(v) }
    }
    pub fn scalar_f64(x: f64) -> Array {
        Array { shape: vec![], data: Data::F64(vec![x]) }
    }
    pub fn string(s: &str) -> Array {
        Array { shape: vec![], data: Data::Str(vec![s.to_string()]) }
    }

    pub fn len(&self) -> usize {
        self.shape.iter().product()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The values as f64, whatever the stored float or integer type.
    pub fn to_f64(&self) -> Option<Vec<f64>> {
        match &self.data {
            Data::F32(v) => Some(v.iter().map(|&x| x as f64).collect()),
            Data::F64(v) => Some(v.clone()),
            Data::I64(v) => Some(v.iter().map(|&x| x as f64).collect()),
            Data::Str(_) => None,
        }
    }

    pub fn as_str(&self) -> Option<&str> {
        match &self.data {
            Data::Str(v) => v.first().map(String::as_str),
            _ => None,
        }
    }
}

/// Serialises one array as `.npy`.
pub fn write_npy(a: &Array) -> Vec<u8> {
    let (descr, body): (String, Vec<u8>) = match &a.data {
        Data::F32(v) => ("<f4".into(), v.iter().flat_map(|x| x.to_le_bytes()).collect()),
        Data::F64(v) => ("<f8".into(), v.iter().flat_map(|x| x.to_le_bytes()).collect()),
        Data::I64(v) => ("<i8".into(), v.iter().flat_map(|x| x.to_le_bytes()).collect()),
        Data::Str(v) => {
            let width = v.iter().map(|s| s.chars().count()).max().unwrap_or(0).max(1);
            let mut b = Vec::new();
            for s in v {
                let mut n = 0;
                for c in s.chars() {
                    b.extend((c as u32).to_le_bytes());
                    n += 1;
                }
                b.extend(std::iter::repeat_n(0u8, 4 * (width - n)));
            }
            (format!("<U{width}"), b)
        }
    };
    let shape = match a.shape.len() {
        0 => "()".to_string(),
        1 => format!("({},)", a.shape[0]),
        _ => format!("({})", a.shape.iter().map(ToString::to_string).collect::<Vec<_>>().join(", ")),
    };
    let mut header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    // Magic (6) + version (2) + length (2) + header + '\n' is padded to a multiple of 64.
    let pad = (64 - (10 + header.len() + 1) % 64) % 64;
    header.extend(std::iter::repeat_n(' ', pad));
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((header.len() as u16).to_le_bytes());
    out.extend(header.as_bytes());
    out.extend(body);
    out
}

fn header_field<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let at = header.find(&format!("'{key}'"))? + key.len() + 2;
    let rest = header[at..].trim_start().strip_prefix(':')?.trim_start();
    if let Some(r) = rest.strip_prefix('(') {
        return Some(&r[..r.find(')')?]);
    }
    if let Some(r) = rest.strip_prefix('\'') {
        return Some(&r[..r.find('\'')?]);
    }
    let end = rest.find([',', '}']).unwrap_or(rest.len());
    Some(rest[..end].trim())
}

/// Parses `.npy` bytes; `name` places errors.
pub fn read_npy(file: &str, name: &str, b: &[u8]) -> Result<Array, FormatError> {
    let err = |what: String| FormatError::new(file, format!("entry '{name}'"), what);
    if b.len() < 10 || &b[..6] != b"\x93NUMPY" {
        return Err(err("not a .npy array (no \\x93NUMPY magic)".into()));
    }
    let (hlen, start): (usize, usize) = match b[6] {
        1 => (u16::from_le_bytes([b[8], b[9]]) as usize, 10),
        2 | 3 if b.len() >= 12 => (u32::from_le_bytes([b[8], b[9], b[10], b[11]]) as usize, 12),
        v => return Err(err(format!("npy format version {v} is not supported"))),
    };
    let header = start
        .checked_add(hlen)
        .and_then(|end| b.get(start..end))
        .ok_or_else(|| err("header runs past the end".into()))?;
    let header = std::str::from_utf8(header).map_err(|_| err("header is not text".into()))?;
    let descr = header_field(header, "descr").ok_or_else(|| err("header has no 'descr'".into()))?;
    if header_field(header, "fortran_order") == Some("True") {
        return Err(err("Fortran-ordered arrays are not supported; save with C order".into()));
    }
    let shape_text = header_field(header, "shape").ok_or_else(|| err("header has no 'shape'".into()))?;
    let shape = shape_text
        .split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .map(|s| {
            s.parse::<usize>().map_err(|_| err(format!("shape '({shape_text})' is not a tuple of sizes")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let n = shape
        .iter()
        .try_fold(1usize, |a, &d| a.checked_mul(d))
        .ok_or_else(|| err(format!("shape {shape:?} is too large")))?;
    let data = &b[start + hlen..];
    let need = |size: usize| -> Result<&[u8], FormatError> {
        let len = n.checked_mul(size).ok_or_else(|| err(format!("shape {shape:?} is too large")))?;
        data.get(..len)
            .ok_or_else(|| err(format!("{} bytes of data for shape {shape:?}, expected {len}", data.len())))
    };
    let (endian, kind) = descr.split_at(1);
    if endian == ">" {
        return Err(err(format!("big-endian dtype '{descr}' is not supported")));
    }
    let data = match kind {
        "f4" => {
            Data::F32(need(4)?.chunks_exact(4).map(|c| f32::from_le_bytes(c.try_into().unwrap())).collect())
        }
        "f8" => {
            Data::F64(need(8)?.chunks_exact(8).map(|c| f64::from_le_bytes(c.try_into().unwrap())).collect())
        }
        "i8" => {
            Data::I64(need(8)?.chunks_exact(8).map(|c| i64::from_le_bytes(c.try_into().unwrap())).collect())
        }
        "i4" => Data::I64(
            need(4)?.chunks_exact(4).map(|c| i32::from_le_bytes(c.try_into().unwrap()) as i64).collect(),
        ),
        k if k.starts_with('U') => {
            let w: usize = k[1..].parse().map_err(|_| err(format!("dtype '{descr}'")))?;
            let raw = need(w.checked_mul(4).ok_or_else(|| err(format!("dtype {descr} is too wide")))?)?;
            Data::Str(
                raw.chunks_exact(4 * w.max(1))
                    .map(|c| {
                        c.chunks_exact(4)
                            .map(|u| u32::from_le_bytes(u.try_into().unwrap()))
                            .take_while(|&u| u != 0)
                            .filter_map(char::from_u32)
                            .collect()
                    })
                    .collect(),
            )
        }
        k if k.starts_with('S') => {
            let w: usize = k[1..].parse().map_err(|_| err(format!("dtype '{descr}'")))?;
            let raw = need(w)?;
            Data::Str(
                raw.chunks_exact(w.max(1))
                    .map(|c| String::from_utf8_lossy(c).trim_end_matches('\0').to_string())
                    .collect(),
            )
        }
        _ => return Err(err(format!("dtype '{descr}' is not supported (float32/64, int32/64, strings)"))),
    };
    Ok(Array { shape, data })
}

/// An `.npz`: each array stored uncompressed as `<name>.npy`, in the given order.
pub fn write_npz<S: AsRef<str>>(entries: &[(S, Array)]) -> Vec<u8> {
    let files: Vec<(String, Vec<u8>)> =
        entries.iter().map(|(name, a)| (format!("{}.npy", name.as_ref()), write_npy(a))).collect();
    super::zip::write(&files)
}

/// The most an `.npz` entry may hold uncompressed (the zip reader's limit).
pub use super::zip::MAX_ENTRY_BYTES;

/// Reads every array of an `.npz` (names without `.npy`).
pub fn read_npz(file: &str, b: &[u8]) -> Result<BTreeMap<String, Array>, FormatError> {
    let mut out = BTreeMap::new();
    for (name, data) in super::zip::read(file, b, "not an .npz (no zip end record)")? {
        let key = name.strip_suffix(".npy").unwrap_or(&name).to_string();
        let array = read_npy(file, &key, &data)?;
        out.insert(key, array);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::formats::zip::u32_at;

    #[test]
    fn npz_round_trips_and_is_deterministic() {
        let entries = vec![
            ("poses", Array::f32(vec![2, 3], vec![1.0, 2.0, 3.0, 4.0, 5.0, -6.5])),
            ("mocap_framerate", Array::scalar_f64(30.0)),
            ("gender", Array::string("female")),
            ("ids", Array { shape: vec![3], data: Data::I64(vec![1, -2, 3]) }),
        ];
        let a = write_npz(&entries);
        assert_eq!(a, write_npz(&entries));
        let back = read_npz("t.npz", &a).unwrap();
        for (k, v) in &entries {
            assert_eq!(&back[*k], v, "{k}");
        }
        // Every .npy header is 64-byte aligned, as numpy writes it.
        let npy = write_npy(&entries[0].1);
        assert_eq!((10 + u16::from_le_bytes([npy[8], npy[9]]) as usize) % 64, 0);
    }

    #[test]
    fn reads_deflated_entries() {
        let npy = write_npy(&Array::f32(vec![4], vec![0.5; 4]));
        let deflated = miniz_oxide::deflate::compress_to_vec(&npy, 6);
        // Rebuild a zip whose one entry is deflated.
        let mut z = write_npz(&[("x", Array::f32(vec![4], vec![0.5; 4]))]);
        let old_len = npy.len();
        let name_len = 5;
        let mut out = Vec::new();
        out.extend(&z[..30 + name_len]);
        out.extend(&deflated);
        let cd_start = 30 + name_len + old_len;
        let cd = z.split_off(cd_start);
        let mut cd = cd;
        out[8] = 8; // method in the local header
        out[18..22].copy_from_slice(&(deflated.len() as u32).to_le_bytes());
        cd[10] = 8;
        cd[20..24].copy_from_slice(&(deflated.len() as u32).to_le_bytes());
        let new_cd = out.len() as u32;
        let eocd = cd.len() - 22;
        cd[eocd + 16..eocd + 20].copy_from_slice(&new_cd.to_le_bytes());
        out.extend(cd);
        let back = read_npz("d.npz", &out).unwrap();
        assert_eq!(back["x"].to_f64().unwrap(), vec![0.5; 4]);
    }

    /// An entry that says it inflates to more than the limit is refused before inflating (one
    /// that inflates to more than it says stops at what it says: the inflater's limit).
    #[test]
    fn a_zip_bomb_is_refused_by_its_declared_size() {
        let mut z = write_npz(&[("x", Array::f32(vec![4], vec![0.5; 4]))]);
        let eocd = z.len() - 22;
        let cd = u32_at(&z, eocd + 16).unwrap() as usize;
        z[cd + 24..cd + 28].copy_from_slice(&u32::MAX.to_le_bytes());
        z[cd + 10] = 8;
        let e = read_npz("bomb.npz", &z).unwrap_err().to_string();
        assert!(e.contains("bomb.npz") && e.contains("256 MiB"), "{e}");
    }

    #[test]
    fn broken_files_name_the_problem() {
        let good = write_npz(&[("poses", Array::f32(vec![2], vec![1.0, 2.0]))]);
        assert!(read_npz("a.npz", b"hello").unwrap_err().to_string().starts_with("a.npz: zip structure"));
        let mut bad = good.clone();
        let i = bad.len() / 2;
        bad[i] ^= 0xff;
        let e = read_npz("b.npz", &bad).unwrap_err().to_string();
        assert!(e.contains("b.npz") && e.contains("poses"), "{e}");
        assert!(read_npz("c.npz", &good[..good.len() - 30]).is_err());
        let e =
            read_npy("f", "x", b"\x93NUMPY\x01\x00\x20\x00{'descr': '<c8', 'shape': (1,), }").unwrap_err();
        assert!(e.to_string().contains("not supported"), "{e}");
    }
}
