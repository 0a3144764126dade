//! ArduPilot's terrain grid (`libraries/AP_Terrain`): where a place falls
//! in the grid of `TERRAIN_SPACING` metres, the places of the grid points,
//! and the ground the vehicle holds from the whole-metre heights it is sent
//! (`height_amsl`: bilinear between the 4 points around a place). Pure:
//! the same maths serves the link that sends `TERRAIN_DATA` and the
//! planner that flies the terrain frame over what the vehicle will hold.
//! Positions use ArduPilot's flat-earth `Location` maths (`get_distance_NE`,
//! `offset`), in single precision as its float builds.

/// Points per side of a `TERRAIN_DATA` sub-block.
pub const MAVLINK_SIZE: u32 = 4;
/// Sub-blocks of a grid block, north.
pub const BLOCK_MUL_X: u32 = 7;
/// Sub-blocks of a grid block, east.
pub const BLOCK_MUL_Y: u32 = 8;
/// Points between grid block origins, north (one 4-point row of overlap).
pub const BLOCK_SPACING_X: u32 = (BLOCK_MUL_X - 1) * MAVLINK_SIZE;
/// Points between grid block origins, east.
pub const BLOCK_SPACING_Y: u32 = (BLOCK_MUL_Y - 1) * MAVLINK_SIZE;
/// Points of a grid block, north (28).
pub const BLOCK_SIZE_X: u32 = MAVLINK_SIZE * BLOCK_MUL_X;
/// Points of a grid block, east (32).
pub const BLOCK_SIZE_Y: u32 = MAVLINK_SIZE * BLOCK_MUL_Y;
/// The 56 bits of a full grid block.
pub const BITMAP_MASK: u64 = (1u64 << (BLOCK_MUL_X * BLOCK_MUL_Y)) - 1;

/// Metres per 1e-7 degree of latitude (ArduPilot's `LOCATION_SCALING_FACTOR`).
pub const LOCATION_SCALING_FACTOR: f32 = 0.011_131_885; // 0.011131884502145034 as a float
/// 1e-7 degrees per metre (`LOCATION_SCALING_FACTOR_INV`).
pub const LOCATION_SCALING_FACTOR_INV: f32 = 89.832_05; // 89.83204953368922 as a float

/// `Location::longitude_scale`: cos(latitude), at least 0.01.
pub fn longitude_scale(lat_e7: i32) -> f32 {
    let scale = (lat_e7 as f32 * (1.0e-7 * std::f32::consts::PI / 180.0)).cos();
    scale.max(0.01)
}

/// `diff_longitude`: `lon1 - lon2` wrapped into ±180°.
fn diff_longitude(lon1: i32, lon2: i32) -> i64 {
    let d = i64::from(lon1) - i64::from(lon2);
    if d > 1_800_000_000 {
        d - 3_600_000_000
    } else if d < -1_800_000_000 {
        d + 3_600_000_000
    } else {
        d
    }
}

fn wrap_longitude(lon: i64) -> i32 {
    let mut l = lon;
    while l > 1_800_000_000 {
        l -= 3_600_000_000;
    }
    while l < -1_800_000_000 {
        l += 3_600_000_000;
    }
    i32::try_from(l).unwrap_or(0)
}

/// `Location::get_distance_NE`: metres north and east from `from` to `to`
/// (degrees × 1e7), longitude scaled at the mean latitude.
pub fn distance_ne(from: (i32, i32), to: (i32, i32)) -> (f32, f32) {
    let mean = ((i64::from(from.0) + i64::from(to.0)) / 2) as i32;
    let north = (i64::from(to.0) - i64::from(from.0)) as f32 * LOCATION_SCALING_FACTOR;
    let east =
        diff_longitude(to.1, from.1) as f32 * LOCATION_SCALING_FACTOR * longitude_scale(mean);
    (north, east)
}

/// `Location::offset`: the place `north`, `east` metres from `at` (degrees × 1e7).
pub fn offset(at: (i32, i32), north: f32, east: f32) -> (i32, i32) {
    let dlat = (north * LOCATION_SCALING_FACTOR_INV) as i32;
    let dlng = ((east * LOCATION_SCALING_FACTOR_INV) / longitude_scale(at.0 + dlat / 2)) as i64;
    let lat = (i64::from(at.0) + i64::from(dlat)).clamp(-900_000_000, 900_000_000) as i32;
    (lat, wrap_longitude(dlng + i64::from(at.1)))
}

/// `calculate_grid_info`: where a place falls in ArduPilot's terrain grid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridInfo {
    /// The whole degrees the grid starts from (floor).
    pub lat_degrees: i32,
    pub lon_degrees: i32,
    /// South-west corner of the 28 × 32 grid block (degrees × 1e7).
    pub grid_lat: i32,
    pub grid_lon: i32,
    /// The block's index from the whole-degree reference.
    pub grid_idx_x: u32,
    pub grid_idx_y: u32,
    /// The point south-west of the place inside the block (0..24, 0..28).
    pub idx_x: u32,
    pub idx_y: u32,
    /// Fractions of a spacing north and east of that point.
    pub frac_x: f32,
    pub frac_y: f32,
}

/// The floor of degrees × 1e7 in whole degrees, as `calculate_grid_info` takes it.
fn whole_degrees(v_e7: i32) -> i32 {
    let v = i64::from(v_e7);
    let shifted = if v < 0 { v - 9_999_999 } else { v };
    (shifted / 10_000_000) as i32
}

/// Where (degrees × 1e7) falls in the grid of `spacing` metres.
pub fn grid_info(lat_e7: i32, lon_e7: i32, spacing: u16) -> GridInfo {
    let lat_degrees = whole_degrees(lat_e7);
    let lon_degrees = whole_degrees(lon_e7);
    let reference = (lat_degrees * 10_000_000, lon_degrees * 10_000_000);
    let (north, east) = distance_ne(reference, (lat_e7, lon_e7));
    let s = f32::from(spacing.max(1));
    let ix = (north / s).max(0.0) as u32;
    let iy = (east / s).max(0.0) as u32;
    let grid_idx_x = ix / BLOCK_SPACING_X;
    let grid_idx_y = iy / BLOCK_SPACING_Y;
    let (grid_lat, grid_lon) = offset(
        reference,
        (grid_idx_x * BLOCK_SPACING_X) as f32 * s,
        (grid_idx_y * BLOCK_SPACING_Y) as f32 * s,
    );
    GridInfo {
        lat_degrees,
        lon_degrees,
        grid_lat,
        grid_lon,
        grid_idx_x,
        grid_idx_y,
        idx_x: ix % BLOCK_SPACING_X,
        idx_y: iy % BLOCK_SPACING_Y,
        frac_x: (north - ix as f32 * s) / s,
        frac_y: (east - iy as f32 * s) / s,
    }
}

/// `grid_bitnum`: the mask bit of the 4 × 4 sub-block holding point (x, y).
pub fn grid_bitnum(idx_x: u32, idx_y: u32) -> u8 {
    let b = idx_y / MAVLINK_SIZE + BLOCK_MUL_Y * (idx_x / MAVLINK_SIZE);
    u8::try_from(b).unwrap_or(u8::MAX)
}

/// The first point (x north, y east) of the sub-block of mask bit `bit`,
/// as `handle_terrain_data` places it.
pub fn bit_origin(bit: u8) -> (u32, u32) {
    let b = u32::from(bit);
    (
        (b / BLOCK_MUL_Y) * MAVLINK_SIZE,
        (b % BLOCK_MUL_Y) * MAVLINK_SIZE,
    )
}

/// `east_blocks`: grid blocks per row of the vehicle's terrain file for the
/// degree square at (`lat_degrees`, `lon_degrees`).
pub fn east_blocks(lat_degrees: i32, lon_degrees: i32, spacing: u16) -> u32 {
    let s = f32::from(spacing.max(1));
    let loc1 = (lat_degrees * 10_000_000, lon_degrees * 10_000_000);
    let loc2 = offset(
        (lat_degrees * 10_000_000, (lon_degrees + 1) * 10_000_000),
        0.0,
        2.0 * s * BLOCK_SIZE_Y as f32,
    );
    let (_, east) = distance_ne(loc1, loc2);
    (east / (s * BLOCK_SPACING_Y as f32)).max(0.0) as u32
}

/// The place (degrees) of point (x north, y east) of the grid block whose
/// south-west corner is `corner` (degrees × 1e7): the position whose
/// `calculate_grid_info` offset from the whole-degree reference is the
/// block's origin plus (x, y) spacings.
pub fn grid_point(corner: (i32, i32), spacing: u16, x: u32, y: u32) -> (f64, f64) {
    let s = f64::from(spacing.max(1));
    let lat_degrees = whole_degrees(corner.0);
    let lon_degrees = whole_degrees(corner.1);
    let reference = (lat_degrees * 10_000_000, lon_degrees * 10_000_000);
    let (n0, e0) = distance_ne(reference, corner);
    // the block's own indices (its corner is a whole number of block spacings out)
    let gx = (f64::from(n0) / (s * f64::from(BLOCK_SPACING_X))).round();
    let gy = (f64::from(e0) / (s * f64::from(BLOCK_SPACING_Y))).round();
    let north = (gx * f64::from(BLOCK_SPACING_X) + f64::from(x)) * s;
    let east = (gy * f64::from(BLOCK_SPACING_Y) + f64::from(y)) * s;
    let lsf = f64::from(LOCATION_SCALING_FACTOR);
    let lat_e7 = f64::from(reference.0) + north / lsf;
    let mean = (f64::from(reference.0) + lat_e7) / 2.0;
    let scale = (mean * 1.0e-7).to_radians().cos().max(0.01);
    let lon_e7 = f64::from(reference.1) + east / (lsf * scale);
    (lat_e7 * 1.0e-7, lon_e7 * 1.0e-7)
}

/// The ground ArduPilot's terrain database holds at a place when it was
/// sent the DEM at `spacing` metres: `height_amsl`, bilinear between the
/// whole-metre heights (rounded to nearest, as `TERRAIN_DATA` carries them)
/// of the 4 grid points around the place. `None` where the DEM lacks one.
pub fn held_height(
    ground: &dyn Fn(f64, f64) -> Option<f64>,
    lat_deg: f64,
    lon_deg: f64,
    spacing: u16,
) -> Option<f64> {
    let lat_e7 = (lat_deg * 1.0e7).round() as i32;
    let lon_e7 = (lon_deg * 1.0e7).round() as i32;
    let info = grid_info(lat_e7, lon_e7, spacing);
    let corner = (info.grid_lat, info.grid_lon);
    let h = |dx: u32, dy: u32| -> Option<f64> {
        let (lat, lon) = grid_point(corner, spacing, info.idx_x + dx, info.idx_y + dy);
        ground(lat, lon).filter(|z| z.is_finite()).map(f64::round)
    };
    let (h00, h01, h10, h11) = (h(0, 0)?, h(0, 1)?, h(1, 0)?, h(1, 1)?);
    let (fx, fy) = (f64::from(info.frac_x), f64::from(info.frac_y));
    let avg1 = (1.0 - fx) * h00 + fx * h10;
    let avg2 = (1.0 - fx) * h01 + fx * h11;
    Some((1.0 - fy) * avg1 + fy * avg2)
}
