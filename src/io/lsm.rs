//! Zeiss LSM: a TIFF whose first directory carries the private tag 34412
//! (CZ_LSMINFO), a little-endian record whose head is fixed: magic
//! (0x0030494C or 0x0040494C), structure size, DimensionX/Y/Z/Channels/Time
//! (i32), data type, thumbnail size, VoxelSizeX/Y/Z (f64, metres), origin,
//! ScanType (u16, offset 88). Layout as in Zeiss's LSM 5 file-format
//! description and the readers that follow it (tifffile, Bio-Formats).
//!
//! The image directories alternate with reduced-resolution thumbnails
//! (NewSubfileType 1, skipped by the TIFF reader); each full directory is
//! one z-plane (z fastest, then t) holding every channel as a sample,
//! usually planar. In an x–z scan (ScanType 1) the picture's rows are z
//! steps, so its pixel height is VoxelSizeZ.

/// The part of CZ_LSMINFO the reader uses.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LsmInfo {
    /// DimensionX.
    pub(crate) size_x: usize,
    /// DimensionY.
    pub(crate) size_y: usize,
    /// DimensionZ.
    pub(crate) size_z: usize,
    /// DimensionChannels.
    pub(crate) channels: usize,
    /// DimensionTime.
    pub(crate) size_t: usize,
    /// VoxelSizeX (µm).
    pub(crate) voxel_x_um: f64,
    /// VoxelSizeY (µm).
    pub(crate) voxel_y_um: f64,
    /// VoxelSizeZ (µm).
    pub(crate) voxel_z_um: f64,
    /// ScanType: 0 x–y–z, 1 x–z, 2 line, 3 time series x–y, 4 x–z time series, …
    pub(crate) scan_type: u16,
}

/// Length of the fixed head read here.
pub(crate) const LSM_INFO_HEAD: usize = 90;

/// Parse the head of a CZ_LSMINFO record.
pub(crate) fn parse_lsm_info(b: &[u8]) -> Result<LsmInfo, String> {
    if b.len() < LSM_INFO_HEAD {
        return Err(format!(
            "CZ_LSMINFO is {} bytes, at least {LSM_INFO_HEAD} expected",
            b.len()
        ));
    }
    let u32_at = |i: usize| u32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    let f64_at = |i: usize| {
        let mut a = [0u8; 8];
        a.copy_from_slice(&b[i..i + 8]);
        f64::from_le_bytes(a)
    };
    let magic = u32_at(0);
    if magic != 0x0030_494C && magic != 0x0040_494C {
        return Err(format!("CZ_LSMINFO magic {magic:#010x} is not Zeiss's"));
    }
    let dim = |i: usize, name: &str| -> Result<usize, String> {
        let v = u32_at(i) as i32;
        if (1..=1_000_000).contains(&v) {
            Ok(v as usize)
        } else {
            Err(format!("CZ_LSMINFO {name} = {v}"))
        }
    };
    Ok(LsmInfo {
        size_x: dim(8, "DimensionX")?,
        size_y: dim(12, "DimensionY")?,
        size_z: dim(16, "DimensionZ")?,
        channels: dim(20, "DimensionChannels")?,
        size_t: dim(24, "DimensionTime")?,
        voxel_x_um: f64_at(40) * 1e6,
        voxel_y_um: f64_at(48) * 1e6,
        voxel_z_um: f64_at(56) * 1e6,
        scan_type: u16::from_le_bytes([b[88], b[89]]),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn head_fields_and_bad_records() {
        let mut b = vec![0u8; 100];
        b[..4].copy_from_slice(&0x0040_494Cu32.to_le_bytes());
        for (i, v) in [(8, 64u32), (12, 32), (16, 3), (20, 2), (24, 1)] {
            b[i..i + 4].copy_from_slice(&v.to_le_bytes());
        }
        b[40..48].copy_from_slice(&0.2e-6f64.to_le_bytes());
        b[48..56].copy_from_slice(&0.2e-6f64.to_le_bytes());
        b[56..64].copy_from_slice(&1.0e-6f64.to_le_bytes());
        b[88] = 1;
        let i = parse_lsm_info(&b).unwrap();
        assert_eq!(
            (i.size_x, i.size_y, i.size_z, i.channels, i.size_t),
            (64, 32, 3, 2, 1)
        );
        assert!((i.voxel_x_um - 0.2).abs() < 1e-12 && (i.voxel_z_um - 1.0).abs() < 1e-12);
        assert_eq!(i.scan_type, 1);
        assert!(parse_lsm_info(&b[..50]).unwrap_err().contains("50 bytes"));
        let mut bad = b.clone();
        bad[0] = 0;
        assert!(parse_lsm_info(&bad).unwrap_err().contains("magic"));
        let mut neg = b;
        neg[20..24].copy_from_slice(&(-1i32).to_le_bytes());
        assert!(parse_lsm_info(&neg)
            .unwrap_err()
            .contains("DimensionChannels"));
    }
}
