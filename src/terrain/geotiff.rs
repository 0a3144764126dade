//! GeoTIFF elevation rasters through the `tiff` crate: one band of any
//! numeric type, GDAL's nodata tag, the GeoKeys for the CRS and the raster
//! type (pixel-is-area / pixel-is-point), placement by pixel scale + tie
//! point or by a non-rotated model transformation.

// An in-memory reader over the file's bytes (not I/O: the CLI read them).
use std::io::Cursor;

use tiff::decoder::{Decoder, DecodingResult, Limits};
use tiff::tags::Tag;
use tiff::{ColorType, TiffError};

use super::{Crs, Dem, GridLayout, TerrainError};

const GT_MODEL_TYPE: u16 = 1024;
const GT_RASTER_TYPE: u16 = 1025;
const GEOGRAPHIC_TYPE: u16 = 2048;
const PROJECTED_CS_TYPE: u16 = 3072;
const PROJECTION: u16 = 3074;
const GEOG_SEMI_MAJOR_AXIS: u16 = 2057;
const GEOG_INV_FLATTENING: u16 = 2059;
const GEO_DOUBLE_PARAMS: u16 = 34736;
const MODEL_TYPE_PROJECTED: u16 = 1;
const MODEL_TYPE_GEOGRAPHIC: u16 = 2;
const RASTER_PIXEL_IS_POINT: u16 = 2;

/// The EPSG code a GeoTIFF's GeoKeys give its grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RasterCrs {
    /// GeographicTypeGeoKey: x longitude, y latitude, degrees.
    Geographic(u16),
    /// ProjectedCSTypeGeoKey: x, y in the projection's units.
    Projected(u16),
}

/// One band of a GeoTIFF as stored: cell (col, row)'s centre at
/// `x0 + col·dx`, `y0 + row·dy` in `crs`, values row-major, NaN where the
/// file has no data (GDAL's nodata, or NaN).
#[derive(Clone, Debug, PartialEq)]
pub struct Raster {
    pub crs: RasterCrs,
    pub width: usize,
    pub height: usize,
    pub x0: f64,
    pub y0: f64,
    pub dx: f64,
    pub dy: f64,
    pub values: Vec<f32>,
    /// ProjectionGeoKey (a user-defined projected CRS names its projection
    /// here, e.g. 16154 UTM zone 54 south).
    pub projection: Option<u16>,
    /// GeogSemiMajorAxisGeoKey and GeogInvFlatteningGeoKey, when given.
    pub ellipsoid: Option<(f64, f64)>,
}

/// A DEM: the raster in WGS84 degrees or a WGS84 UTM zone.
pub(super) fn parse(file: &str, bytes: &[u8]) -> Result<Dem, TerrainError> {
    let r = raster(file, bytes)?;
    let crs = match r.crs {
        RasterCrs::Geographic(4326) => Crs::Geographic,
        RasterCrs::Projected(code @ 32601..=32660) => Crs::Utm {
            zone: (code - 32600) as u8,
            north: true,
        },
        RasterCrs::Projected(code @ 32701..=32760) => Crs::Utm {
            zone: (code - 32700) as u8,
            north: false,
        },
        RasterCrs::Geographic(code) | RasterCrs::Projected(code) => {
            return Err(TerrainError::UnsupportedCrs {
                file: file.to_string(),
                epsg: u32::from(code),
            })
        }
    };
    Dem::from_grid(
        file,
        GridLayout {
            crs,
            width: r.width,
            height: r.height,
            x0: r.x0,
            y0: r.y0,
            dx: r.dx,
            dy: r.dy,
        },
        r.values,
    )
}

/// Reads one band of a GeoTIFF of any numeric type and any EPSG CRS
/// (placement, nodata); the caller decides what the CRS may be.
pub fn raster(file: &str, bytes: &[u8]) -> Result<Raster, TerrainError> {
    let corrupt = |e: TiffError| TerrainError::CorruptTiff {
        file: file.to_string(),
        reason: e.to_string(),
    };
    let unsupported = |reason: String| TerrainError::Unsupported {
        file: file.to_string(),
        reason,
    };
    let mut limits = Limits::default();
    // a DEM of a field is small; refuse a buffer over 1 GiB rather than
    // trying to allocate it
    limits.decoding_buffer_size = 1 << 30;
    let mut dec = Decoder::new(Cursor::new(bytes))
        .map_err(corrupt)?
        .with_limits(limits);
    let (w, h) = dec.dimensions().map_err(corrupt)?;
    match dec.colortype().map_err(corrupt)? {
        ColorType::Gray(_) => {}
        ColorType::Multiband { num_samples, .. } => {
            return Err(unsupported(format!(
                "has {num_samples} bands; a DEM is one band of heights"
            )))
        }
        other => {
            return Err(unsupported(format!(
                "is a {other:?} image; a DEM is one band of heights"
            )))
        }
    }

    let keys = dec
        .find_tag(Tag::GeoKeyDirectoryTag)
        .map_err(corrupt)?
        .ok_or_else(|| {
            unsupported("has no GeoKeyDirectory: a plain TIFF, not a GeoTIFF".to_string())
        })?
        .into_u16_vec()
        .map_err(corrupt)?;
    let key = |id: u16| geo_key(&keys, id);
    let doubles = dec
        .find_tag(Tag::GeoDoubleParamsTag)
        .map_err(corrupt)?
        .map(|v| v.into_f64_vec())
        .transpose()
        .map_err(corrupt)?
        .unwrap_or_default();
    let double_key = |id: u16| geo_double_key(&keys, &doubles, id);
    let ellipsoid = double_key(GEOG_SEMI_MAJOR_AXIS).zip(double_key(GEOG_INV_FLATTENING));
    let projection = key(PROJECTION);
    let model = match key(GT_MODEL_TYPE) {
        Some(MODEL_TYPE_GEOGRAPHIC) => match key(GEOGRAPHIC_TYPE) {
            Some(code) => RasterCrs::Geographic(code),
            None => {
                return Err(unsupported(
                    "a geographic GeoTIFF without its GeographicTypeGeoKey (EPSG code)".to_string(),
                ))
            }
        },
        Some(MODEL_TYPE_PROJECTED) => match key(PROJECTED_CS_TYPE) {
            Some(code) => RasterCrs::Projected(code),
            None => {
                return Err(unsupported(
                    "a projected GeoTIFF without its ProjectedCSTypeGeoKey (EPSG code)".to_string(),
                ))
            }
        },
        Some(other) => {
            return Err(unsupported(format!(
                "GTModelTypeGeoKey {other} is neither projected (1) nor geographic (2)"
            )))
        }
        None => return Err(unsupported("has no GTModelTypeGeoKey".to_string())),
    };
    // pixel-is-area (the default): raster (0, 0) is the corner of the first
    // cell, whose centre is half a cell in; pixel-is-point: it is the centre
    let centre = if key(GT_RASTER_TYPE) == Some(RASTER_PIXEL_IS_POINT) {
        0.0
    } else {
        0.5
    };

    let mut f64_tag = |tag: Tag| {
        dec.find_tag(tag)
            .map_err(corrupt)?
            .map(|v| v.into_f64_vec())
            .transpose()
            .map_err(corrupt)
    };
    let scale = f64_tag(Tag::ModelPixelScaleTag)?;
    let tie = f64_tag(Tag::ModelTiepointTag)?;
    let transform = f64_tag(Tag::ModelTransformationTag)?;
    let (x0, y0, dx, dy) = match (scale, tie, transform) {
        (Some(s), Some(t), _) if s.len() >= 2 && t.len() >= 6 => (
            t[3] + (centre - t[0]) * s[0],
            t[4] - (centre - t[1]) * s[1],
            s[0],
            -s[1],
        ),
        (_, _, Some(m)) if m.len() >= 8 => {
            if m[1] != 0.0 || m[4] != 0.0 {
                return Err(unsupported(
                    "a rotated or sheared raster (ModelTransformation); warp it north-up first"
                        .to_string(),
                ));
            }
            (m[0] * centre + m[3], m[5] * centre + m[7], m[0], m[5])
        }
        _ => {
            return Err(unsupported(
                "has no ModelPixelScale + ModelTiepoint nor ModelTransformation: its cells cannot be placed"
                    .to_string(),
            ))
        }
    };

    let nodata = match dec.find_tag(Tag::GdalNodata).map_err(corrupt)? {
        Some(v) => {
            let text = v.into_string().map_err(corrupt)?;
            let text = text.trim_matches(|c: char| c == '\0' || c.is_whitespace());
            Some(
                text.parse::<f64>()
                    .map_err(|_| unsupported(format!("GDAL_NODATA `{text}` is not a number")))?,
            )
        }
        None => None,
    };

    let data = dec.read_image().map_err(corrupt)?;
    let values = to_heights(data, nodata).ok_or_else(|| {
        unsupported("half-precision samples are not read; store the DEM as 32-bit float".into())
    })?;
    Ok(Raster {
        crs: model,
        width: w as usize,
        height: h as usize,
        x0,
        y0,
        dx,
        dy,
        values,
        projection,
        ellipsoid,
    })
}

/// A DOUBLE GeoKey, stored in GeoDoubleParams at the entry's offset.
fn geo_double_key(dir: &[u16], doubles: &[f64], id: u16) -> Option<f64> {
    let n = usize::from(*dir.get(3)?);
    dir.get(4..4 + 4 * n)?
        .chunks_exact(4)
        .find(|e| e[0] == id && e[1] == GEO_DOUBLE_PARAMS && e[2] == 1)
        .and_then(|e| doubles.get(usize::from(e[3])).copied())
}

/// A GeoKey stored in the directory itself (location 0), as GeoTIFF puts
/// every SHORT key.
fn geo_key(dir: &[u16], id: u16) -> Option<u16> {
    let n = usize::from(*dir.get(3)?);
    dir.get(4..4 + 4 * n)?
        .chunks_exact(4)
        .find(|e| e[0] == id && e[1] == 0)
        .map(|e| e[3])
}

fn to_heights(data: DecodingResult, nodata: Option<f64>) -> Option<Vec<f32>> {
    fn conv<T: Copy + Into<f64>>(v: Vec<T>, nodata: Option<f64>) -> Vec<f32> {
        v.into_iter()
            .map(|x| {
                let x: f64 = x.into();
                if x.is_nan() || nodata.is_some_and(|n| n == x) {
                    f32::NAN
                } else {
                    x as f32
                }
            })
            .collect()
    }
    fn conv_wide<T: Copy>(v: Vec<T>, nodata: Option<f64>, f: fn(T) -> f64) -> Vec<f32> {
        v.into_iter()
            .map(|x| {
                let x = f(x);
                if x.is_nan() || nodata.is_some_and(|n| n == x) {
                    f32::NAN
                } else {
                    x as f32
                }
            })
            .collect()
    }
    Some(match data {
        DecodingResult::U8(v) => conv(v, nodata),
        DecodingResult::U16(v) => conv(v, nodata),
        DecodingResult::U32(v) => conv(v, nodata),
        DecodingResult::I8(v) => conv(v, nodata),
        DecodingResult::I16(v) => conv(v, nodata),
        DecodingResult::I32(v) => conv(v, nodata),
        DecodingResult::F32(v) => conv(v, nodata),
        DecodingResult::F64(v) => conv(v, nodata),
        DecodingResult::U64(v) => conv_wide(v, nodata, |x| x as f64),
        DecodingResult::I64(v) => conv_wide(v, nodata, |x| x as f64),
        DecodingResult::F16(_) => return None,
    })
}
