//! SRTM `.hgt` tiles: big-endian 16-bit heights, 1201² (3″) or 3601² (1″)
//! samples, rows north to south, the tile located by its name (the
//! south-west corner, `N45E006.hgt`); -32768 is a void.

use super::{Crs, Dem, GridLayout, TerrainError};

const VOID: i16 = -32768;

pub(super) fn parse(file: &str, bytes: &[u8]) -> Result<Dem, TerrainError> {
    let n = match bytes.len() {
        2_884_802 => 1201,
        25_934_402 => 3601,
        len => {
            return Err(TerrainError::HgtSize {
                file: file.to_string(),
                len,
            })
        }
    };
    let (lat0, lon0) = locate(file).ok_or_else(|| TerrainError::HgtName {
        file: file.to_string(),
    })?;
    let values = bytes
        .chunks_exact(2)
        .map(|b| {
            let v = i16::from_be_bytes([b[0], b[1]]);
            if v == VOID {
                f32::NAN
            } else {
                f32::from(v)
            }
        })
        .collect();
    let step = 1.0 / (n - 1) as f64;
    Dem::from_grid(
        file,
        GridLayout {
            crs: Crs::Geographic,
            width: n,
            height: n,
            x0: f64::from(lon0),
            y0: f64::from(lat0) + 1.0,
            dx: step,
            dy: -step,
        },
        values,
    )
}

/// The tile's south-west corner from its file name (any directory before it).
fn locate(file: &str) -> Option<(i32, i32)> {
    let base = file.rsplit(['/', '\\']).next()?;
    let b = base.as_bytes();
    if b.len() < 7 {
        return None;
    }
    let digits = |s: &[u8]| -> Option<i32> {
        s.iter().try_fold(0i32, |acc, &c| {
            c.is_ascii_digit().then(|| acc * 10 + i32::from(c - b'0'))
        })
    };
    let lat = digits(&b[1..3])?;
    let lon = digits(&b[4..7])?;
    let lat = match b[0].to_ascii_uppercase() {
        b'N' => lat,
        b'S' => -lat,
        _ => return None,
    };
    let lon = match b[3].to_ascii_uppercase() {
        b'E' => lon,
        b'W' => -lon,
        _ => return None,
    };
    ((-90..=89).contains(&lat) && (-180..=179).contains(&lon)).then_some((lat, lon))
}
