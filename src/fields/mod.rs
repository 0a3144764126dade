//! Field data from farm software (issue 18): one reader ("driver", GDAL's
//! habit) per format, each yielding the same [`FieldSet`].
//!
//! Readers are pure: they see the main file and its companions through a
//! [`Vfs`] (the command line gives a folder on disk, this module gives the
//! inside of a `.zip`), do no I/O of their own, and return what they
//! repaired (a ring closed, rings reoriented, a byte-order mark dropped) as
//! `notes` beside the result, never silently. What they cannot read is one
//! [`FieldsError`] naming the file, what is wrong and where.
//!
//! Coordinates are `[lon, lat]` degrees on WGS84 (GeoJSON order) whatever
//! order the file used; areas are geodesic on the WGS84 ellipsoid.

mod area;
mod classes;
mod error;
mod import;
mod isoxml;
mod kml;
mod poly;
mod qgc;
mod raster;
mod scenario_src;
mod shp;
mod simplify;
mod summary;
mod vfs;

#[cfg(test)]
mod tests;

pub use area::{geodesic_area_m2, Ring};
pub use classes::{RateStep, AUTO_CLASSES};
pub use error::FieldsError;
pub use import::{select, to_scenario, ImportOptions, ZoneRates, DEFAULT_RATE_L_HA};
pub use simplify::{inward, Simplified};
pub use summary::{summary, FieldSummary, Summary};
pub use vfs::{MemVfs, Vfs, ZipVfs};

use geo::{MultiPolygon, Polygon};

/// A `[lon, lat]` position in degrees.
pub type LonLat = [f64; 2];

/// Which reader a file needs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Format {
    Isoxml,
    Kml,
    Kmz,
    Shapefile,
    Poly,
    Fence,
    QgcPlan,
    Geotiff,
    Geojson,
    Scenario,
}

impl Format {
    pub fn name(self) -> &'static str {
        match self {
            Format::Isoxml => "isoxml",
            Format::Kml => "kml",
            Format::Kmz => "kmz",
            Format::Shapefile => "shapefile",
            Format::Poly => "poly",
            Format::Fence => "fence",
            Format::QgcPlan => "qgc-plan",
            Format::Geotiff => "geotiff",
            Format::Geojson => "geojson",
            Format::Scenario => "scenario",
        }
    }
}

/// What an exclusion polygon is (ISOXML PLN types 3..8, 11).
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ExclusionKind {
    Water,
    Building,
    Road,
    Obstacle,
    Buffer,
    Other,
}

impl ExclusionKind {
    pub fn name(self) -> &'static str {
        match self {
            ExclusionKind::Water => "water",
            ExclusionKind::Building => "building",
            ExclusionKind::Road => "road",
            ExclusionKind::Obstacle => "obstacle",
            ExclusionKind::Buffer => "buffer",
            ExclusionKind::Other => "other",
        }
    }
}

/// An area inside (or beside) a field that is not ordinary crop.
#[derive(Clone, Debug, PartialEq)]
pub struct Exclusion {
    pub kind: ExclusionKind,
    /// The name the file gives it, if any.
    pub name: Option<String>,
    /// Its outline; empty when the file only gives lines or points.
    pub area: MultiPolygon<f64>,
}

/// The unit of an application rate, converted from the ISO 11783-11 DDI.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum RateUnit {
    /// Litres per hectare (DDI 0x0001, volume per area).
    #[serde(rename = "L/ha")]
    LitresPerHa,
    /// Kilograms per hectare (DDI 0x0006, mass per area).
    #[serde(rename = "kg/ha")]
    KgPerHa,
    /// Count (seeds, plants) per hectare (DDI 0x000B).
    #[serde(rename = "1/ha")]
    CountPerHa,
    /// Millimetres (DDI 0x0010, setpoint spacing).
    #[serde(rename = "mm")]
    Mm,
    /// Kilograms per cubic metre (DDI 0x0079, product density).
    #[serde(rename = "kg/m3")]
    KgPerM3,
    /// A zone number with no rate (a zone raster).
    #[serde(rename = "zone")]
    Zone,
}

impl RateUnit {
    pub fn name(self) -> &'static str {
        match self {
            RateUnit::LitresPerHa => "L/ha",
            RateUnit::KgPerHa => "kg/ha",
            RateUnit::CountPerHa => "1/ha",
            RateUnit::Mm => "mm",
            RateUnit::KgPerM3 => "kg/m3",
            RateUnit::Zone => "zone",
        }
    }
}

/// A prescription (treatment) zone: where a rate applies.
#[derive(Clone, Debug, PartialEq)]
pub struct Zone {
    /// The zone's name or code in the file.
    pub name: String,
    pub rate: f64,
    pub unit: RateUnit,
    /// Where it applies (empty when the file gives none, e.g. a default zone).
    pub area: MultiPolygon<f64>,
    /// Its area, m²: the polygons' geodesic area, or the grid cells'.
    pub area_m2: f64,
    /// Its outline traced along grid or raster cells (a staircase, which
    /// an importer simplifies), not drawn as polygons.
    pub traced: bool,
}

/// One field (or ISOXML partfield).
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    pub id: String,
    pub name: String,
    /// Outer rings with their holes; empty for a field without geometry.
    pub boundary: MultiPolygon<f64>,
    /// Vertices of the largest outer ring as in the file (no closing repeat).
    pub outer_vertices: usize,
    /// Holes as in the file.
    pub holes: usize,
    pub exclusions: Vec<Exclusion>,
    pub zones: Vec<Zone>,
    /// What the field holds that an importer does not use (headland,
    /// guidance lines), one line each.
    pub ignored: Vec<String>,
}

impl Field {
    /// Geodesic area of the boundary (outer minus holes), m²; `None`
    /// without geometry.
    pub fn area_m2(&self) -> Option<f64> {
        if self.boundary.0.is_empty() {
            None
        } else {
            Some(geodesic_area_m2(&self.boundary))
        }
    }

    /// The outer ring of the largest part, with its holes.
    pub fn main_polygon(&self) -> Option<&Polygon<f64>> {
        self.boundary
            .0
            .iter()
            .max_by(|a, b| area::planar_abs(a).total_cmp(&area::planar_abs(b)))
    }
}

/// What a file holds.
#[derive(Clone, Debug, PartialEq)]
pub struct FieldSet {
    pub format: Format,
    pub fields: Vec<Field>,
    /// Repairs and oddities, one line each.
    pub notes: Vec<String>,
}

/// Reads `main` (a name in `vfs`) with the reader its name and content
/// call for; a file without any field is refused.
pub fn read(vfs: &dyn Vfs, main: &str) -> Result<FieldSet, FieldsError> {
    read_with(vfs, main, &ReadOptions::default())
}

/// How a reader treats what a file leaves open.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReadOptions {
    /// A continuous raster (not a zone map) read as rates in L/ha, classed
    /// into rate zones by this step; `None`: its outline only.
    pub rate_step: Option<RateStep>,
    /// A classed raster's regions smaller than this (m²) join a neighbour.
    pub min_zone_m2: f64,
}

/// A classed raster's regions under this area join a neighbour, m²: four
/// squares of the default 5 m swath.
pub const MIN_CLASS_ZONE_M2: f64 = 100.0;

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            rate_step: None,
            min_zone_m2: MIN_CLASS_ZONE_M2,
        }
    }
}

/// [`read`] with options.
pub fn read_with(vfs: &dyn Vfs, main: &str, opt: &ReadOptions) -> Result<FieldSet, FieldsError> {
    let set = read_any(vfs, main, opt)?;
    if set.fields.is_empty() {
        let why = match set.format {
            Format::Isoxml => "no partfield (PFD)",
            Format::Kml | Format::Kmz => "no Placemark with a Polygon",
            Format::Shapefile => "no polygon record",
            Format::QgcPlan => "no survey or structure-scan polygon, no inclusion geofence",
            _ => "no polygon",
        };
        return Err(FieldsError::NoField {
            file: main.to_string(),
            why: why.to_string(),
        });
    }
    Ok(set)
}

fn read_any(vfs: &dyn Vfs, main: &str, opt: &ReadOptions) -> Result<FieldSet, FieldsError> {
    let bytes = vfs.read(main)?;
    let lower = main.to_ascii_lowercase();
    let ext = lower.rsplit_once('.').map(|(_, e)| e).unwrap_or("");
    match ext {
        "zip" => read_zip(main, bytes),
        "kmz" => kml::read_kmz(main, &bytes),
        "kml" => kml::read_kml(main, &bytes, Format::Kml),
        "shp" => shp::read(vfs, main, &bytes),
        "plan" => qgc::read(main, &bytes),
        "tif" | "tiff" => raster::read(main, &bytes, opt),
        "toml" => scenario_src::read(main, &bytes),
        "json" | "geojson" => scenario_src::read(main, &bytes),
        "xml" => isoxml::read(vfs, main, &bytes),
        "txt" | "poly" | "fen" | "fence" => poly::read(main, &bytes),
        _ => {
            let head = String::from_utf8_lossy(&bytes[..bytes.len().min(512)]).to_string();
            let t = head.trim_start_matches('\u{feff}').trim_start();
            if t.starts_with('<') && t.contains("ISO11783") {
                isoxml::read(vfs, main, &bytes)
            } else if t.starts_with('<') {
                kml::read_kml(main, &bytes, Format::Kml)
            } else if t.starts_with('{') {
                scenario_src::read(main, &bytes)
            } else {
                poly::read(main, &bytes)
            }
        }
    }
}

/// A `.zip`: ISOXML (a TASKDATA.XML inside, any case, any folder) or a
/// zipped shapefile set.
fn read_zip(main: &str, bytes: Vec<u8>) -> Result<FieldSet, FieldsError> {
    let z = ZipVfs::new(main, bytes)?;
    let names = z.list();
    if let Some(td) = names
        .iter()
        .filter(|n| {
            let base = n.rsplit('/').next().unwrap_or(n);
            base.eq_ignore_ascii_case("TASKDATA.XML")
        })
        .min_by_key(|n| n.matches('/').count())
    {
        let data = z.read(td)?;
        let mut set = isoxml::read(&z, td, &data).map_err(|e| e.inside(main))?;
        set.notes
            .iter_mut()
            .for_each(|n| *n = n.replace(td.as_str(), &format!("{main}!{td}")));
        if td.rsplit('/').next() != Some("TASKDATA.XML") {
            set.notes.insert(
                0,
                format!("{main}: main file is `{td}` (read whatever its case)"),
            );
        }
        return Ok(set);
    }
    if let Some(shp) = names
        .iter()
        .find(|n| n.to_ascii_lowercase().ends_with(".shp"))
    {
        let data = z.read(shp)?;
        return shp::read(&z, shp, &data).map_err(|e| e.inside(main));
    }
    Err(FieldsError::NoField {
        file: main.to_string(),
        why: "the zip holds neither a TASKDATA.XML nor a .shp".to_string(),
    })
}
