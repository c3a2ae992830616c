//! A ZIP archive of stored (uncompressed) entries, the container ImageJ's
//! ROI Manager reads a RoiSet from (PKWARE APPNOTE 6.3: local file headers,
//! central directory, end record; no ZIP64, no data descriptors).
//!
//! Written by hand rather than with the `zip` crate: an ROI set is a few
//! kB of small entries that deflate would hardly shrink, a stored archive
//! is three fixed records per entry, and the `zip` crate with its deflate
//! feature brings a dozen crates into the build for it. The CRC-32 comes
//! from `crc32fast`, already in the tree through `png`. Every entry is
//! dated 1980-01-01 00:00 (the format's epoch), so the same ROIs give the
//! same bytes.

use crate::error::{Error, Result};

/// MS-DOS date of 1980-01-01: (year − 1980) << 9 | month << 5 | day.
const DOS_DATE: u16 = (1 << 5) | 1;

/// Stored ZIP archive of `entries` (name, bytes), in the order given.
/// Names must be unique, non-empty and short enough for a 16-bit length;
/// the archive must stay below 4 GiB (no ZIP64).
pub(crate) fn zip_stored(entries: &[(String, Vec<u8>)]) -> Result<Vec<u8>> {
    let bad = |m: String| Error::output("zip archive", m);
    if entries.len() > u16::MAX as usize {
        return Err(bad(format!("{} entries (at most 65535)", entries.len())));
    }
    let mut out: Vec<u8> = Vec::new();
    let mut central: Vec<u8> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for (name, data) in entries {
        if name.is_empty() || name.len() > u16::MAX as usize || !seen.insert(name.as_str()) {
            return Err(bad(format!(
                "entry name {name:?} is empty, too long or repeated"
            )));
        }
        let offset = u32::try_from(out.len()).map_err(|_| bad("archive over 4 GiB".into()))?;
        let size = u32::try_from(data.len()).map_err(|_| bad("entry over 4 GiB".into()))?;
        let crc = crc32fast::hash(data);
        // Local file header.
        out.extend_from_slice(&0x0403_4b50u32.to_le_bytes());
        common_fields(&mut out, crc, size, name.len() as u16);
        out.extend_from_slice(&0u16.to_le_bytes()); // extra field length
        out.extend_from_slice(name.as_bytes());
        out.extend_from_slice(data);
        // Central directory record.
        central.extend_from_slice(&0x0201_4b50u32.to_le_bytes());
        central.extend_from_slice(&20u16.to_le_bytes()); // made by: MS-DOS, spec 2.0
        common_fields(&mut central, crc, size, name.len() as u16);
        for v in [0u16, 0, 0, 0] {
            // extra length, comment length, disk number, internal attributes
            central.extend_from_slice(&v.to_le_bytes());
        }
        central.extend_from_slice(&0u32.to_le_bytes()); // external attributes
        central.extend_from_slice(&offset.to_le_bytes());
        central.extend_from_slice(name.as_bytes());
    }
    let cd_offset = u32::try_from(out.len()).map_err(|_| bad("archive over 4 GiB".into()))?;
    let cd_size = central.len() as u32;
    out.extend_from_slice(&central);
    // End of central directory.
    out.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
    let n = entries.len() as u16;
    for v in [0u16, 0, n, n] {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&cd_size.to_le_bytes());
    out.extend_from_slice(&cd_offset.to_le_bytes());
    out.extend_from_slice(&0u16.to_le_bytes()); // comment length
    Ok(out)
}

/// The fields local header and central record share, from "version needed"
/// to the name length.
fn common_fields(out: &mut Vec<u8>, crc: u32, size: u32, name_len: u16) {
    for v in [10u16, 0, 0, 0, DOS_DATE] {
        // version needed 1.0, flags, method 0 (stored), time, date
        out.extend_from_slice(&v.to_le_bytes());
    }
    out.extend_from_slice(&crc.to_le_bytes());
    out.extend_from_slice(&size.to_le_bytes()); // compressed
    out.extend_from_slice(&size.to_le_bytes()); // uncompressed
    out.extend_from_slice(&name_len.to_le_bytes());
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The CRC-32 of "123456789" is the standard check value 0xCBF43926
    /// (ISO-HDLC), and the records sit where the end record says.
    #[test]
    fn records_and_checksums_are_where_the_format_puts_them() {
        let entries = vec![
            ("a.roi".to_string(), b"123456789".to_vec()),
            ("b.roi".to_string(), vec![]),
        ];
        let zip = zip_stored(&entries).unwrap();
        let le32 = |at: usize| u32::from_le_bytes(zip[at..at + 4].try_into().unwrap());
        let le16 = |at: usize| u16::from_le_bytes(zip[at..at + 2].try_into().unwrap());
        assert_eq!(le32(0), 0x0403_4b50);
        assert_eq!(le32(14), 0xCBF4_3926);
        assert_eq!(&zip[30..35], b"a.roi");
        assert_eq!(&zip[35..44], b"123456789");
        let end = zip.len() - 22;
        assert_eq!(le32(end), 0x0605_4b50);
        assert_eq!(le16(end + 10), 2);
        let cd = le32(end + 16) as usize;
        assert_eq!(le32(cd), 0x0201_4b50);
        assert_eq!(le32(end + 12) as usize, end - cd);
        // The second entry's local header offset in its central record.
        let second = cd + 46 + 5;
        assert_eq!(le32(second + 42) as usize, 30 + 5 + 9);
    }

    #[test]
    fn repeated_names_are_refused() {
        let e = vec![("x".to_string(), vec![1]), ("x".to_string(), vec![2])];
        assert!(zip_stored(&e).is_err());
    }
}
