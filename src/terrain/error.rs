//! The terrain layer's error: one line naming the DEM file and the problem.

use thiserror::Error;

/// Why a DEM file was refused, or why the DEM cannot serve a job. `Display`
/// is one lower-case line that names the file.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum TerrainError {
    /// The file name says neither GeoTIFF nor SRTM `.hgt`.
    #[error("{file}: not a DEM sprayplan reads (expected a GeoTIFF `.tif`/`.tiff` or an SRTM `.hgt` tile)")]
    UnknownKind { file: String },
    /// The TIFF structure could not be decoded (corrupt or truncated).
    #[error("{file}: corrupt or truncated GeoTIFF: {reason}")]
    CorruptTiff { file: String, reason: String },
    /// A readable TIFF that is not a one-band elevation raster sprayplan can place.
    #[error("{file}: {reason}")]
    Unsupported { file: String, reason: String },
    /// A GeoTIFF in a coordinate reference system sprayplan does not project.
    #[error(
        "{file}: unsupported CRS EPSG:{epsg} (sprayplan reads EPSG:4326 and the WGS84 UTM zones \
         EPSG:32601-32660 / 32701-32760)"
    )]
    UnsupportedCrs { file: String, epsg: u32 },
    /// An `.hgt` tile whose size is neither 1″ nor 3″ SRTM.
    #[error(
        "{file}: {len} bytes is not an SRTM tile (a 3″ tile is 1201×1201 = 2884802 bytes, a 1″ \
         tile 3601×3601 = 25934402 bytes)"
    )]
    HgtSize { file: String, len: usize },
    /// An `.hgt` file whose name does not locate it (`N45E006.hgt`).
    #[error(
        "{file}: an SRTM tile is located by its name, like `N45E006.hgt` (its south-west corner)"
    )]
    HgtName { file: String },
    /// A place the job needs that the DEM does not cover.
    #[error("{file}: the DEM does not cover {what}: it is {by_m:.1} m outside the DEM's cells")]
    NotCovered {
        file: String,
        what: String,
        by_m: f64,
    },
    /// A place the job needs where the DEM has no data.
    #[error("{file}: the DEM has no data under {what}")]
    NoData { file: String, what: String },
    /// `origin.alt` disagrees with the DEM: the wrong DEM or datum.
    #[error(
        "origin.alt {origin_alt:.1} m is {:.1} m from the DEM's {dem_alt:.1} m at the origin \
         ({file}); the most allowed is 10 m: the wrong DEM or a different vertical datum",
        (origin_alt - dem_alt).abs()
    )]
    OriginAlt {
        file: String,
        origin_alt: f64,
        dem_alt: f64,
    },
    #[error(
        "--alt-frame terrain (terrain.frame) is ArduPilot only: PX4 missions have no terrain \
         frame (MAV_FRAME_GLOBAL_TERRAIN_ALT); with a DEM, PX4 flies AMSL (the default)"
    )]
    TerrainFrameOnPx4,
    #[error("--alt-frame terrain (terrain.frame) needs a DEM: give terrain.dem or --dem")]
    TerrainFrameWithoutDem,
    #[error(
        "with its interstitial waypoints over the terrain the sortie needs {needed} mission items, \
         more than the {limit} the vehicle keeps: give more sorties room (a smaller tank or \
         endurance) or raise --max-items"
    )]
    TooManyItems { needed: usize, limit: usize },
    #[error("item {seq}: an interstitial waypoint does not convert to a latitude/longitude")]
    Position { seq: usize },
    /// The 3D walk found the vehicle out of its band over the ground.
    #[error(
        "{leg} flies {above_ground:.2} m above the ground at ({:.1}, {:.1}) m: {}",
        at.x,
        at.y,
        if *spraying {
            format!("spraying must hold {want:.2} m within {tol:.2} m")
        } else {
            format!("never lower than {:.2} m (altitude - terrain_tolerance)", want - tol)
        }
    )]
    Unsafe {
        leg: String,
        at: crate::scenario::model::Pt,
        above_ground: f64,
        want: f64,
        tol: f64,
        spraying: bool,
    },
    /// A sprayed leg too steep for the vertical speed limits to keep the
    /// planned rate (docs/terrain.md, "Slopes").
    #[error(
        "{leg} {verb} at a {slope_pct:.1} % slope: with {key} {limit:.2} m/s the firmware flies \
         it at {ground:.2} m/s over the ground instead of the spraying speed {speed:.2} m/s, and \
         {why}"
    )]
    TooSteep {
        leg: String,
        verb: &'static str,
        slope_pct: f64,
        limit: f64,
        key: &'static str,
        ground: f64,
        speed: f64,
        why: String,
    },
    #[error("{leg} passes {clearance:.2} m over obstacle {obstacle}; at least 1 m is needed")]
    ObstacleTooClose {
        leg: String,
        obstacle: String,
        clearance: f64,
    },
}
