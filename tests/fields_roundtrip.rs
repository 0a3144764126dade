//! Property round trips (issue 18): random fields with holes, anywhere on
//! the globe, written as KML, as a Shapefile in the field's WGS84 UTM zone
//! (with its `.prj`) and as ISOXML, read back by `sprayplan::fields` with
//! every vertex within 1 cm, the same vertex and hole counts and the same
//! geodesic area. The writers use the crates (quick-xml, shapefile, utm),
//! not the readers' code. 24 cases per format, from a fixed seed.

use geo::{Coord, LineString, MultiPolygon, Polygon};
use proptest::prelude::*;
use quick_xml::events::{BytesDecl, BytesEnd, BytesStart, BytesText, Event};
use quick_xml::Writer;
use sprayplan::fields::{self, geodesic_area_m2, MemVfs};
use std::io::Cursor;

/// A field: outer ring and holes, `[lon, lat]` degrees, open (no closing repeat).
#[derive(Clone, Debug)]
struct Shape {
    outer: Vec<[f64; 2]>,
    holes: Vec<Vec<[f64; 2]>>,
}

/// ENU metres around (lat0, lon0) to degrees (a local spherical step: the
/// round trip compares the degrees written with the degrees read).
fn to_deg(lat0: f64, lon0: f64, e: f64, n: f64) -> [f64; 2] {
    let r = 6_378_137.0;
    [
        lon0 + (e / (r * lat0.to_radians().cos())).to_degrees(),
        lat0 + (n / r).to_degrees(),
    ]
}

/// A star-shaped outer ring (radii 120-300 m at sorted angles) and up to
/// three square holes of 10-20 m at 50 m from the centre, apart from each other.
fn shape() -> impl Strategy<Value = Shape> {
    (
        -60.0f64..60.0,
        -179.0f64..179.0,
        prop::collection::vec((0.0f64..1.0, 120.0f64..300.0), 5..24),
        0usize..4,
        10.0f64..20.0,
        0.0f64..std::f64::consts::TAU,
    )
        .prop_map(|(lat0, lon0, spokes, nholes, side, turn)| {
            let n = spokes.len();
            let outer = spokes
                .iter()
                .enumerate()
                .map(|(k, (jit, r))| {
                    // one spoke per sector, jittered inside it
                    let a = (k as f64 + 0.1 + 0.8 * jit) / n as f64 * std::f64::consts::TAU;
                    to_deg(lat0, lon0, r * a.cos(), r * a.sin())
                })
                .collect();
            let holes = (0..nholes)
                .map(|h| {
                    let a = turn + h as f64 * std::f64::consts::TAU / 3.0;
                    let (cx, cy) = (50.0 * a.cos(), 50.0 * a.sin());
                    let s = side / 2.0;
                    [(-s, -s), (-s, s), (s, s), (s, -s)]
                        .iter()
                        .map(|(dx, dy)| to_deg(lat0, lon0, cx + dx, cy + dy))
                        .collect()
                })
                .collect();
            Shape { outer, holes }
        })
}

fn closed(r: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut v = r.to_vec();
    if let Some(f) = r.first() {
        v.push(*f);
    }
    v
}

fn geo_shape(s: &Shape) -> MultiPolygon<f64> {
    let ls = |r: &[[f64; 2]]| {
        LineString(
            closed(r)
                .iter()
                .map(|p| Coord { x: p[0], y: p[1] })
                .collect(),
        )
    };
    MultiPolygon(vec![Polygon::new(
        ls(&s.outer),
        s.holes.iter().map(|h| ls(h)).collect(),
    )])
}

/// Metres between two `[lon, lat]` points (local, for a cm check).
fn dist_m(a: [f64; 2], b: [f64; 2]) -> f64 {
    let dn = (a[1] - b[1]).to_radians() * 6_378_137.0;
    let de = (a[0] - b[0]).to_radians() * 6_378_137.0 * a[1].to_radians().cos();
    dn.hypot(de)
}

/// Every ring written has a ring read with the same vertex count, each
/// vertex within 1 cm of one read (rings may come back reoriented or
/// started elsewhere).
fn check(written: &Shape, read: &fields::FieldSet, what: &str) -> Result<(), TestCaseError> {
    prop_assert_eq!(read.fields.len(), 1, "{}: {:?}", what, read.notes);
    let f = &read.fields[0];
    prop_assert_eq!(
        f.outer_vertices,
        written.outer.len(),
        "{}: outer vertices",
        what
    );
    prop_assert_eq!(f.holes, written.holes.len(), "{}: holes", what);
    prop_assert_eq!(f.boundary.0.len(), 1, "{}: one polygon", what);
    let poly = &f.boundary.0[0];
    let ring_pts = |ls: &LineString<f64>| -> Vec<[f64; 2]> {
        let mut v: Vec<[f64; 2]> = ls.0.iter().map(|c| [c.x, c.y]).collect();
        if v.len() > 1 && v.first() == v.last() {
            v.pop();
        }
        v
    };
    let mut read_rings = vec![ring_pts(poly.exterior())];
    read_rings.extend(poly.interiors().iter().map(ring_pts));
    let mut want_rings = vec![written.outer.clone()];
    want_rings.extend(written.holes.iter().cloned());
    for (k, want) in want_rings.iter().enumerate() {
        let found = read_rings.iter().any(|got| {
            got.len() == want.len()
                && want
                    .iter()
                    .all(|w| got.iter().any(|g| dist_m(*w, *g) < 0.01))
        });
        prop_assert!(found, "{}: ring {} not read back within 1 cm", what, k);
    }
    let a_w = geodesic_area_m2(&geo_shape(written));
    let a_r = f.area_m2().unwrap_or(0.0);
    prop_assert!(
        (a_w - a_r).abs() < 1e-6 * a_w + 0.01,
        "{}: area {} read, {} written",
        what,
        a_r,
        a_w
    );
    Ok(())
}

fn xml_writer() -> Writer<Cursor<Vec<u8>>> {
    let mut w = Writer::new_with_indent(Cursor::new(Vec::new()), b' ', 1);
    w.write_event(Event::Decl(BytesDecl::new("1.0", Some("UTF-8"), None)))
        .unwrap_or_else(|e| panic!("{e}"));
    w
}

fn start(w: &mut Writer<Cursor<Vec<u8>>>, tag: &str, attrs: &[(&str, String)]) {
    let mut e = BytesStart::new(tag);
    for (k, v) in attrs {
        e.push_attribute((*k, v.as_str()));
    }
    w.write_event(Event::Start(e))
        .unwrap_or_else(|e| panic!("{e}"));
}

fn end(w: &mut Writer<Cursor<Vec<u8>>>, tag: &str) {
    w.write_event(Event::End(BytesEnd::new(tag)))
        .unwrap_or_else(|e| panic!("{e}"));
}

fn text(w: &mut Writer<Cursor<Vec<u8>>>, t: &str) {
    w.write_event(Event::Text(BytesText::new(t)))
        .unwrap_or_else(|e| panic!("{e}"));
}

fn kml(s: &Shape) -> Vec<u8> {
    let mut w = xml_writer();
    start(
        &mut w,
        "kml",
        &[("xmlns", "http://www.opengis.net/kml/2.2".to_string())],
    );
    start(&mut w, "Document", &[]);
    start(&mut w, "Placemark", &[]);
    start(&mut w, "name", &[]);
    text(&mut w, "round trip");
    end(&mut w, "name");
    start(&mut w, "Polygon", &[]);
    let ring = |w: &mut Writer<Cursor<Vec<u8>>>, tag: &str, r: &[[f64; 2]]| {
        start(w, tag, &[]);
        start(w, "LinearRing", &[]);
        start(w, "coordinates", &[]);
        let t: Vec<String> = closed(r)
            .iter()
            .map(|p| format!("{},{},0", p[0], p[1]))
            .collect();
        text(w, &t.join(" "));
        end(w, "coordinates");
        end(w, "LinearRing");
        end(w, tag);
    };
    ring(&mut w, "outerBoundaryIs", &s.outer);
    for h in &s.holes {
        ring(&mut w, "innerBoundaryIs", h);
    }
    end(&mut w, "Polygon");
    end(&mut w, "Placemark");
    end(&mut w, "Document");
    end(&mut w, "kml");
    w.into_inner().into_inner()
}

fn isoxml(s: &Shape) -> Vec<u8> {
    let mut w = xml_writer();
    start(
        &mut w,
        "ISO11783_TaskData",
        &[
            ("VersionMajor", "4".to_string()),
            ("VersionMinor", "3".to_string()),
            ("ManagementSoftwareManufacturer", "round trip".to_string()),
            ("ManagementSoftwareVersion", "1".to_string()),
            ("DataTransferOrigin", "1".to_string()),
        ],
    );
    start(
        &mut w,
        "PFD",
        &[
            ("A", "PFD1".to_string()),
            ("C", "round trip".to_string()),
            ("D", "0".to_string()),
        ],
    );
    start(&mut w, "PLN", &[("A", "1".to_string())]);
    let lsg = |w: &mut Writer<Cursor<Vec<u8>>>, ty: &str, r: &[[f64; 2]]| {
        start(w, "LSG", &[("A", ty.to_string())]);
        for p in closed(r) {
            let e = BytesStart::new("PNT").with_attributes([
                ("A", "2"),
                ("C", format!("{}", p[1]).as_str()),
                ("D", format!("{}", p[0]).as_str()),
            ]);
            w.write_event(Event::Empty(e))
                .unwrap_or_else(|e| panic!("{e}"));
        }
        end(w, "LSG");
    };
    lsg(&mut w, "1", &s.outer);
    for h in &s.holes {
        lsg(&mut w, "2", h);
    }
    end(&mut w, "PLN");
    end(&mut w, "PFD");
    end(&mut w, "ISO11783_TaskData");
    w.into_inner().into_inner()
}

/// The zone of the ring's first vertex, and the `.prj` of that WGS84 UTM zone.
fn utm_zone(s: &Shape) -> (u8, bool, String) {
    let p = s.outer[0];
    let zone = utm::lat_lon_to_zone_number(p[1], p[0]);
    let north = p[1] >= 0.0;
    let epsg = if north { 32600 } else { 32700 } + u32::from(zone);
    let prj = format!(
        "PROJCS[\"WGS 84 / UTM zone {zone}{}\",GEOGCS[\"WGS 84\",DATUM[\"WGS_1984\",SPHEROID[\"WGS 84\",6378137,298.257223563]],PRIMEM[\"Greenwich\",0],UNIT[\"degree\",0.0174532925199433]],PROJECTION[\"Transverse_Mercator\"],PARAMETER[\"latitude_of_origin\",0],PARAMETER[\"central_meridian\",{}],PARAMETER[\"scale_factor\",0.9996],PARAMETER[\"false_easting\",500000],PARAMETER[\"false_northing\",{}],UNIT[\"metre\",1],AUTHORITY[\"EPSG\",\"{epsg}\"]]",
        if north { "N" } else { "S" },
        i32::from(zone) * 6 - 183,
        if north { 0 } else { 10_000_000 },
    );
    (zone, north, prj)
}

/// `.shp`, `.shx` and `.prj` of the shape in its UTM zone.
fn shapefile_files(s: &Shape) -> MemVfs {
    let (zone, north, prj) = utm_zone(s);
    let proj = |r: &[[f64; 2]]| -> Vec<shapefile::Point> {
        closed(r)
            .iter()
            .map(|p| {
                let (mut n, e, _) = utm::to_utm_wgs84(p[1], p[0], zone);
                // the crate's false northing follows the point's hemisphere
                if north && p[1] < 0.0 {
                    n -= 10_000_000.0;
                }
                shapefile::Point::new(e, n)
            })
            .collect()
    };
    let mut rings = vec![shapefile::PolygonRing::Outer(proj(&s.outer))];
    rings.extend(
        s.holes
            .iter()
            .map(|h| shapefile::PolygonRing::Inner(proj(h))),
    );
    let poly = shapefile::Polygon::with_rings(rings);
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let shp = dir.path().join("f.shp");
    {
        let mut w = shapefile::ShapeWriter::from_path(&shp).unwrap_or_else(|e| panic!("{e}"));
        w.write_shape(&poly).unwrap_or_else(|e| panic!("{e}"));
        w.finalize().unwrap_or_else(|e| panic!("{e}"));
    }
    let read = |n: &str| std::fs::read(dir.path().join(n)).unwrap_or_else(|e| panic!("{n}: {e}"));
    MemVfs::new()
        .with("f.shp", read("f.shp"))
        .with("f.shx", read("f.shx"))
        .with("f.prj", prj.into_bytes())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 24,
        rng_seed: proptest::test_runner::RngSeed::Fixed(18),
        ..ProptestConfig::default()
    })]

    #[test]
    fn kml_round_trips_within_a_centimetre(s in shape()) {
        let vfs = MemVfs::new().with("f.kml", kml(&s));
        let set = fields::read(&vfs, "f.kml").map_err(|e| TestCaseError::fail(e.to_string()))?;
        check(&s, &set, "kml")?;
    }

    #[test]
    fn utm_shapefile_round_trips_within_a_centimetre(s in shape()) {
        let vfs = shapefile_files(&s);
        let set = fields::read(&vfs, "f.shp").map_err(|e| TestCaseError::fail(e.to_string()))?;
        check(&s, &set, "shapefile")?;
    }

    #[test]
    fn isoxml_round_trips_within_a_centimetre(s in shape()) {
        let vfs = MemVfs::new().with("TASKDATA.XML", isoxml(&s));
        let set = fields::read(&vfs, "TASKDATA.XML").map_err(|e| TestCaseError::fail(e.to_string()))?;
        check(&s, &set, "isoxml")?;
    }
}
