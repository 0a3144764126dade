//! Terrain: a digital elevation model (DEM) read from a GeoTIFF or an SRTM
//! `.hgt` tile, and the ground height under any WGS84 position.
//!
//! Pure: a reader takes the file's bytes and its name (the CLI reads the
//! file); elevations are metres above mean sea level as the DEM stores them
//! (SRTM and most national DEMs: EGM96 / geoid heights, the AMSL the
//! autopilots fly `MAV_FRAME_GLOBAL` in).

mod error;
mod geotiff;
pub mod grid;
pub mod heights;
mod hgt;
pub mod lift;
#[cfg(test)]
mod lift_tests;
pub mod profile;
pub mod surface;
#[cfg(test)]
mod tests;

pub use error::TerrainError;
pub use geotiff::{raster as read_geotiff_raster, Raster, RasterCrs};

/// The coordinate reference system of a DEM's grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Crs {
    /// EPSG:4326: x is longitude, y latitude, in degrees.
    Geographic,
    /// A WGS84 UTM zone (EPSG:326zz north, 327zz south): x easting, y
    /// northing, in metres.
    Utm { zone: u8, north: bool },
}

impl Crs {
    /// The EPSG code of this CRS.
    pub fn epsg(&self) -> u32 {
        match *self {
            Crs::Geographic => 4326,
            Crs::Utm { zone, north: true } => 32600 + u32::from(zone),
            Crs::Utm { zone, north: false } => 32700 + u32::from(zone),
        }
    }

    /// WGS84 latitude / longitude (degrees) to this CRS's (x, y).
    pub fn project(&self, lat_deg: f64, lon_deg: f64) -> (f64, f64) {
        match *self {
            Crs::Geographic => (lon_deg, lat_deg),
            Crs::Utm { zone, north } => {
                // the `utm` crate puts the false northing on by the point's
                // own hemisphere; the zone's hemisphere decides here
                let (mut northing, easting, _) = utm::to_utm_wgs84(lat_deg, lon_deg, zone);
                let south_offset = lat_deg <= 0.0;
                if north && south_offset {
                    northing -= 10_000_000.0;
                } else if !north && !south_offset {
                    northing += 10_000_000.0;
                }
                (easting, northing)
            }
        }
    }
}

/// A regular elevation grid: cell centres at `x0 + c·dx`, `y0 + r·dy` in its
/// CRS (row 0 first in the file, usually the northern edge, so `dy < 0`).
#[derive(Clone, Debug, PartialEq)]
pub struct Dem {
    name: String,
    crs: Crs,
    width: usize,
    height: usize,
    x0: f64,
    y0: f64,
    dx: f64,
    dy: f64,
    /// Row-major heights in metres; NaN where the DEM has no data.
    values: Vec<f32>,
}

/// The layout of a grid for [`Dem::from_grid`]: cell (0, 0)'s centre and the
/// step per column and per row, in the CRS's units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridLayout {
    pub crs: Crs,
    pub width: usize,
    pub height: usize,
    pub x0: f64,
    pub y0: f64,
    pub dx: f64,
    pub dy: f64,
}

const EPS: f64 = 1e-9;

impl Dem {
    /// Reads a DEM from a file's bytes; the name's extension picks the
    /// reader (`.tif` / `.tiff` GeoTIFF, `.hgt` SRTM, which the name locates).
    pub fn from_bytes(file_name: &str, bytes: &[u8]) -> Result<Dem, TerrainError> {
        let lower = file_name.to_ascii_lowercase();
        if lower.ends_with(".tif") || lower.ends_with(".tiff") {
            geotiff::parse(file_name, bytes)
        } else if lower.ends_with(".hgt") {
            hgt::parse(file_name, bytes)
        } else {
            Err(TerrainError::UnknownKind {
                file: file_name.to_string(),
            })
        }
    }

    /// A DEM from a grid in memory (`values` row-major, NaN for no data).
    pub fn from_grid(
        name: &str,
        layout: GridLayout,
        values: Vec<f32>,
    ) -> Result<Dem, TerrainError> {
        let unsupported = |reason: String| TerrainError::Unsupported {
            file: name.to_string(),
            reason,
        };
        let GridLayout {
            crs,
            width,
            height,
            x0,
            y0,
            dx,
            dy,
        } = layout;
        if width < 2 || height < 2 {
            return Err(unsupported(format!(
                "a {width}×{height} grid is too small (bilinear heights need at least 2×2 cells)"
            )));
        }
        if width.checked_mul(height) != Some(values.len()) {
            return Err(unsupported(format!(
                "{} values for a {width}×{height} grid",
                values.len()
            )));
        }
        if !(dx.is_finite() && dy.is_finite() && x0.is_finite() && y0.is_finite())
            || dx == 0.0
            || dy == 0.0
        {
            return Err(unsupported(format!(
                "the grid's placement is degenerate (origin {x0}, {y0}, step {dx}, {dy})"
            )));
        }
        Ok(Dem {
            name: name.to_string(),
            crs,
            width,
            height,
            x0,
            y0,
            dx,
            dy,
            values,
        })
    }

    /// The file name the DEM was read from.
    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn crs(&self) -> Crs {
        self.crs
    }

    pub fn layout(&self) -> GridLayout {
        GridLayout {
            crs: self.crs,
            width: self.width,
            height: self.height,
            x0: self.x0,
            y0: self.y0,
            dx: self.dx,
            dy: self.dy,
        }
    }

    /// The stored height of cell (`col`, `row`), None on no data or outside.
    pub fn cell(&self, col: usize, row: usize) -> Option<f64> {
        if col >= self.width || row >= self.height {
            return None;
        }
        let v = self.values[row * self.width + col];
        (!v.is_nan()).then_some(f64::from(v))
    }

    /// Fractional (column, row) of a position; may lie outside the grid.
    fn fractional(&self, lat_deg: f64, lon_deg: f64) -> (f64, f64) {
        let (x, y) = self.crs.project(lat_deg, lon_deg);
        ((x - self.x0) / self.dx, (y - self.y0) / self.dy)
    }

    /// The ground height (metres AMSL) at a WGS84 position, bilinear between
    /// the four surrounding cell centres; None outside the grid's cell
    /// centres or where any of the four has no data.
    pub fn elevation(&self, lat_deg: f64, lon_deg: f64) -> Option<f64> {
        let (fc, fr) = self.fractional(lat_deg, lon_deg);
        let (wm, hm) = ((self.width - 1) as f64, (self.height - 1) as f64);
        if !(fc >= -EPS && fc <= wm + EPS && fr >= -EPS && fr <= hm + EPS) {
            return None;
        }
        let fc = fc.clamp(0.0, wm);
        let fr = fr.clamp(0.0, hm);
        let c0 = (fc.floor() as usize).min(self.width - 2);
        let r0 = (fr.floor() as usize).min(self.height - 2);
        let (tc, tr) = (fc - c0 as f64, fr - r0 as f64);
        // a cell with no weight (the position on its neighbours' edge or
        // centre) does not need data
        let mut z = 0.0;
        for (dc, dr, w) in [
            (0, 0, (1.0 - tc) * (1.0 - tr)),
            (1, 0, tc * (1.0 - tr)),
            (0, 1, (1.0 - tc) * tr),
            (1, 1, tc * tr),
        ] {
            if w > 0.0 {
                z += w * self.cell(c0 + dc, r0 + dr)?;
            }
        }
        Some(z)
    }

    /// How far (metres, about) a position is outside the grid's cell
    /// centres; None when it is inside.
    pub fn outside_by_m(&self, lat_deg: f64, lon_deg: f64) -> Option<f64> {
        let (fc, fr) = self.fractional(lat_deg, lon_deg);
        let (wm, hm) = ((self.width - 1) as f64, (self.height - 1) as f64);
        let oc = if fc < 0.0 {
            -fc
        } else if fc > wm {
            fc - wm
        } else {
            0.0
        };
        let or = if fr < 0.0 {
            -fr
        } else if fr > hm {
            fr - hm
        } else {
            0.0
        };
        if oc <= EPS && or <= EPS {
            return None;
        }
        let (sx, sy) = self.cell_size_at_m(lat_deg);
        Some((oc * sx).hypot(or * sy))
    }

    /// The ground size (metres, east and north) of one cell near `lat_deg`.
    pub fn cell_size_at_m(&self, lat_deg: f64) -> (f64, f64) {
        match self.crs {
            Crs::Geographic => {
                let phi = lat_deg.to_radians();
                // metres per degree of longitude and latitude on WGS84
                let m_lon = 111_412.84 * phi.cos() - 93.5 * (3.0 * phi).cos();
                let m_lat = 111_132.92 - 559.82 * (2.0 * phi).cos() + 1.175 * (4.0 * phi).cos();
                (self.dx.abs() * m_lon, self.dy.abs() * m_lat)
            }
            Crs::Utm { .. } => (self.dx.abs(), self.dy.abs()),
        }
    }

    /// The smaller side of a cell near `lat_deg`, metres: the resolution a
    /// path is read off the DEM at.
    pub fn resolution_m(&self, lat_deg: f64) -> f64 {
        let (sx, sy) = self.cell_size_at_m(lat_deg);
        sx.min(sy)
    }
}
