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
}
