//! A reader of ImageJ `.roi` files and RoiSet `.zip` archives for the tests,
//! written from the layout ImageJ's RoiDecoder documentation publishes
//! (64-byte big-endian header: "Iout", version at 4, type at 6, top, left,
//! bottom, right at 8..16, point count at 16, stroke colour at 40, options
//! at 50, position at 56, second-header offset at 60; x then y as 16-bit
//! offsets from (left, top) from byte 64, then — with the sub-pixel option
//! (128) — x then y as absolute floats; second header: channel, slice,
//! frame, name offset, name length in UTF-16 characters) and PKWARE's ZIP
//! layout (stored entries only, found through the central directory), not
//! from the writer under test.

#![allow(dead_code)]

/// What a `.roi` file holds.
#[derive(Debug, Clone, PartialEq)]
pub struct ReadRoi {
    pub version: u16,
    pub type_code: u8,
    pub top: i16,
    pub left: i16,
    pub bottom: i16,
    pub right: i16,
    pub stroke_argb: u32,
    pub options: u16,
    pub position: u32,
    pub channel: u32,
    pub slice: u32,
    pub frame: u32,
    pub name: String,
    /// The float coordinates (sub-pixel), else the integer ones.
    pub points: Vec<[f32; 2]>,
    /// The integer coordinates, made absolute.
    pub integer_points: Vec<[i32; 2]>,
}

/// `N` bytes at `at`, or an error naming where the data ends.
fn take<const N: usize>(b: &[u8], at: usize) -> Result<[u8; N], String> {
    b.get(at..at + N)
        .map(|s| s.try_into().unwrap())
        .ok_or_else(|| format!("data ends before byte {}", at + N))
}

fn be16(b: &[u8], at: usize) -> Result<u16, String> {
    take(b, at).map(u16::from_be_bytes)
}

fn be32(b: &[u8], at: usize) -> Result<u32, String> {
    take(b, at).map(u32::from_be_bytes)
}

fn le16(b: &[u8], at: usize) -> Result<u16, String> {
    take(b, at).map(u16::from_le_bytes)
}

fn le32(b: &[u8], at: usize) -> Result<u32, String> {
    take(b, at).map(u32::from_le_bytes)
}

/// Decode one `.roi` file.
pub fn read_roi(b: &[u8]) -> Result<ReadRoi, String> {
    if b.get(0..4) != Some(b"Iout".as_slice()) {
        return Err("no Iout magic".into());
    }
    let version = be16(b, 4)?;
    let type_code = *b.get(6).ok_or("short header")?;
    let n = be16(b, 16)? as usize;
    let (top, left) = (be16(b, 8)? as i16, be16(b, 10)? as i16);
    let options = be16(b, 50)?;
    let mut integer_points = Vec::with_capacity(n);
    for i in 0..n {
        let x = be16(b, 64 + 2 * i)? as i16 as i32 + left as i32;
        let y = be16(b, 64 + 2 * (n + i))? as i16 as i32 + top as i32;
        integer_points.push([x, y]);
    }
    let points = if options & 128 != 0 && version >= 222 {
        let base = 64 + 4 * n;
        (0..n)
            .map(|i| {
                Ok([
                    f32::from_bits(be32(b, base + 4 * i)?),
                    f32::from_bits(be32(b, base + 4 * (n + i))?),
                ])
            })
            .collect::<Result<Vec<_>, String>>()?
    } else {
        integer_points
            .iter()
            .map(|p| [p[0] as f32, p[1] as f32])
            .collect()
    };
    let h2 = be32(b, 60)? as usize;
    let (mut channel, mut slice, mut frame, mut name) = (0, 0, 0, String::new());
    if h2 > 0 {
        channel = be32(b, h2)?;
        slice = be32(b, h2 + 4)?;
        frame = be32(b, h2 + 8)?;
        let (at, len) = (be32(b, h2 + 12)? as usize, be32(b, h2 + 16)? as usize);
        let units = (0..len)
            .map(|i| be16(b, at + 2 * i))
            .collect::<Result<Vec<u16>, String>>()?;
        name = String::from_utf16(&units).map_err(|e| e.to_string())?;
    }
    Ok(ReadRoi {
        version,
        type_code,
        top,
        left,
        bottom: be16(b, 12)? as i16,
        right: be16(b, 14)? as i16,
        stroke_argb: be32(b, 40)?,
        options,
        position: be32(b, 56)?,
        channel,
        slice,
        frame,
        name,
        points,
        integer_points,
    })
}

/// Decode a RoiSet: every entry of the archive through its central
/// directory record, checked against its local header (stored only).
pub fn read_roi_set(zip: &[u8]) -> Result<Vec<(String, ReadRoi)>, String> {
    let end = zip.len().checked_sub(22).ok_or("too short for a zip")?;
    if le32(zip, end)? != 0x0605_4b50 {
        return Err("no end-of-central-directory record (or a comment)".into());
    }
    let count = le16(zip, end + 10)? as usize;
    let mut at = le32(zip, end + 16)? as usize;
    let mut out = Vec::with_capacity(count);
    for _ in 0..count {
        if le32(zip, at)? != 0x0201_4b50 {
            return Err(format!("no central record at {at}"));
        }
        let method = le16(zip, at + 10)?;
        let size = le32(zip, at + 20)? as usize;
        let name_len = le16(zip, at + 28)? as usize;
        let skip = le16(zip, at + 30)? as usize + le16(zip, at + 32)? as usize;
        let local = le32(zip, at + 42)? as usize;
        let name = String::from_utf8(zip[at + 46..at + 46 + name_len].to_vec())
            .map_err(|e| e.to_string())?;
        if method != 0 {
            return Err(format!("{name}: method {method}, not stored"));
        }
        if le32(zip, local)? != 0x0403_4b50 || le16(zip, local + 26)? as usize != name_len {
            return Err(format!("{name}: local header does not match"));
        }
        let data_at = local + 30 + name_len + le16(zip, local + 28)? as usize;
        let data = zip
            .get(data_at..data_at + size)
            .ok_or("entry past the end")?;
        out.push((
            name.clone(),
            read_roi(data).map_err(|e| format!("{name}: {e}"))?,
        ));
        at += 46 + name_len + skip;
    }
    Ok(out)
}
