//! Zip archives as fallgen uses them: an `.npz` (a zip of `.npy`) and the *my falls* download
//! (a dataset folder in one file). Written deterministically (fixed timestamps, stored, no
//! compression); read stored or deflated, every size and offset checked before it is used.

use super::FormatError;

/// The most an entry may hold uncompressed: a motion of 24 joints at 120 fps for an hour is
/// about 120 MB as float64. An entry that says it holds more is refused before anything is
/// inflated.
pub const MAX_ENTRY_BYTES: usize = 256 << 20;

/// The most all entries of one archive may hold together, uncompressed.
pub const MAX_TOTAL_BYTES: usize = 1 << 30;

/// A zip of `files` (name, bytes), stored, in the given order.
pub fn write(files: &[(String, Vec<u8>)]) -> Vec<u8> {
    let mut out = Vec::new();
    let mut central = Vec::new();
    // 1980-01-01 00:00: a fixed DOS time, so that the bytes depend on the content alone.
    let (time, date) = (0u16, (1u16 << 5) | 1);
    for (name, data) in files {
        let crc = crc32fast::hash(data);
        let offset = out.len() as u32;
        let header = |sig: u32, out: &mut Vec<u8>, central: bool| {
            out.extend(sig.to_le_bytes());
            if central {
                out.extend(20u16.to_le_bytes()); // made by
            }
            out.extend(20u16.to_le_bytes()); // needed
            out.extend(0u16.to_le_bytes()); // flags
            out.extend(0u16.to_le_bytes()); // stored
            out.extend(time.to_le_bytes());
            out.extend(date.to_le_bytes());
            out.extend(crc.to_le_bytes());
            out.extend((data.len() as u32).to_le_bytes());
            out.extend((data.len() as u32).to_le_bytes());
            out.extend((name.len() as u16).to_le_bytes());
            out.extend(0u16.to_le_bytes()); // extra
            if central {
                out.extend(0u16.to_le_bytes()); // comment
                out.extend(0u16.to_le_bytes()); // disk
                out.extend(0u16.to_le_bytes()); // internal attributes
                out.extend(0u32.to_le_bytes()); // external attributes
                out.extend(offset.to_le_bytes());
            }
            out.extend(name.as_bytes());
        };
        header(0x0403_4b50, &mut out, false);
        out.extend(data);
        header(0x0201_4b50, &mut central, true);
    }
    let cd_offset = out.len() as u32;
    out.extend(&central);
    out.extend(0x0605_4b50u32.to_le_bytes());
    out.extend([0u8; 4]);
    out.extend((files.len() as u16).to_le_bytes());
    out.extend((files.len() as u16).to_le_bytes());
    out.extend((central.len() as u32).to_le_bytes());
    out.extend(cd_offset.to_le_bytes());
    out.extend(0u16.to_le_bytes());
    out
}

pub(crate) fn u16_at(b: &[u8], i: usize) -> Option<u16> {
    Some(u16::from_le_bytes(b.get(i..i.checked_add(2)?)?.try_into().ok()?))
}
pub(crate) fn u32_at(b: &[u8], i: usize) -> Option<u32> {
    Some(u32::from_le_bytes(b.get(i..i.checked_add(4)?)?.try_into().ok()?))
}

/// Every entry of the zip `b` (`file` names it in errors; `not_zip` is what to say when it is
/// no zip at all), in the archive's order. Folders are left out; a name given twice is refused.
pub fn read(file: &str, b: &[u8], not_zip: &str) -> Result<Vec<(String, Vec<u8>)>, FormatError> {
    let zip_err = |what: &str| FormatError::new(file, "zip structure", what.to_string());
    let eocd = (0..b.len().saturating_sub(21))
        .rev()
        .take(66_000)
        .find(|&i| u32_at(b, i) == Some(0x0605_4b50))
        .ok_or_else(|| zip_err(not_zip))?;
    let count = u16_at(b, eocd + 10).unwrap_or(0) as usize;
    let mut at = u32_at(b, eocd + 16).unwrap_or(0) as usize;
    let mut out: Vec<(String, Vec<u8>)> = Vec::new();
    let mut names = std::collections::HashSet::new();
    let mut total = 0usize;
    for _ in 0..count {
        if u32_at(b, at) != Some(0x0201_4b50) {
            return Err(zip_err("central directory is damaged"));
        }
        let bad = || zip_err("central directory entry runs past the end");
        let method = u16_at(b, at + 10).ok_or_else(bad)?;
        let crc = u32_at(b, at + 16).ok_or_else(bad)?;
        let csize = u32_at(b, at + 20).ok_or_else(bad)? as usize;
        let usize_ = u32_at(b, at + 24).ok_or_else(bad)? as usize;
        let nlen = u16_at(b, at + 28).ok_or_else(bad)? as usize;
        let elen = u16_at(b, at + 30).ok_or_else(bad)? as usize;
        let clen = u16_at(b, at + 32).ok_or_else(bad)? as usize;
        let local = u32_at(b, at + 42).ok_or_else(bad)? as usize;
        let name = String::from_utf8_lossy(b.get(at + 46..at + 46 + nlen).ok_or_else(bad)?).to_string();
        at += 46 + nlen + elen + clen;
        if name.ends_with('/') {
            continue;
        }
        let entry_err = |what: String| FormatError::new(file, format!("entry '{name}'"), what);
        if usize_ > MAX_ENTRY_BYTES || (method == 0 && csize > MAX_ENTRY_BYTES) {
            return Err(entry_err(format!(
                "it says it holds {} bytes, more than the {} MiB an entry may hold",
                usize_.max(csize),
                MAX_ENTRY_BYTES >> 20
            )));
        }
        total += usize_.max(csize);
        if total > MAX_TOTAL_BYTES {
            return Err(entry_err(format!(
                "the archive says it holds more than the {} MiB one may hold",
                MAX_TOTAL_BYTES >> 20
            )));
        }
        if !names.insert(name.clone()) {
            return Err(entry_err("the archive holds two entries of this name".into()));
        }
        if u32_at(b, local) != Some(0x0403_4b50) {
            return Err(entry_err("local header is missing".into()));
        }
        // Offsets from the file are added with a check: on wasm32 a usize is 32 bits.
        let start = local.checked_add(
            30 + u16_at(b, local + 26).unwrap_or(0) as usize + u16_at(b, local + 28).unwrap_or(0) as usize,
        );
        let raw = start
            .and_then(|s| Some(s..s.checked_add(csize)?))
            .and_then(|r| b.get(r))
            .ok_or_else(|| entry_err("data runs past the end of the file".into()))?;
        let data = match method {
            0 => raw.to_vec(),
            8 => miniz_oxide::inflate::decompress_to_vec_with_limit(raw, usize_.max(1))
                .map_err(|e| entry_err(format!("deflate data is corrupt ({e:?})")))?,
            m => {
                return Err(entry_err(format!(
                    "compression method {m} is not supported (stored or deflate)"
                )));
            }
        };
        if crc32fast::hash(&data) != crc {
            return Err(entry_err("checksum mismatch: the file is corrupt".into()));
        }
        out.push((name, data));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn archives_round_trip_and_refuse_a_name_twice() {
        let files = vec![("a/manifest.json".to_string(), b"{}".to_vec()), ("a/x.npz".into(), vec![1, 2, 3])];
        let z = write(&files);
        assert_eq!(read("t.zip", &z, "no zip").unwrap(), files);
        let twice = write(&[files[0].clone(), files[0].clone()]);
        let e = read("t.zip", &twice, "no zip").unwrap_err().to_string();
        assert!(e.contains("two entries"), "{e}");
        assert_eq!(read("t.zip", b"PK", "no zip").unwrap_err().to_string(), "t.zip: zip structure: no zip");
    }
}
