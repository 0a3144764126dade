//! GeoTIFF zone rasters as a field input (issue 18): `fields`, `import` and
//! `plan FILE --field` on the corpus rasters, and the broken rasters refused
//! with exit 2, one line naming the file, nothing written.

use std::path::{Path, PathBuf};
use std::process::Output;
mod common;
use common::*;

fn raster(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/fields/geotiff")
        .join(name)
}

fn refused(o: &Output, file: &Path, what: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains(s(file)), "names the file: {err}");
    assert!(err.contains(what), "`{what}` in: {err}");
    assert!(!err.contains("panicked"), "{err}");
}

/// A zone raster under 100 ha imports and plans as an area job (the plan
/// runs every area check before writing).
#[test]
fn a_zone_raster_imports_and_plans_as_an_area_job() {
    let d = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let tif = raster("pyprecag_area2_5m_blockgrid.tif");
    let scen = d.path().join("f.json");
    let o = run(&["import", s(&tif), "-o", s(&scen)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&scen).unwrap_or_default())
            .unwrap_or_else(|e| panic!("{e}"));
    // the outline of the data cells: 28 corners of the 5 m staircase
    assert_eq!(sc["field"]["boundary"].as_array().map(Vec::len), Some(28));
    let out = d.path().join("f.waypoints");
    let o = run(&[
        "plan",
        s(&tif),
        "--field",
        "1",
        "--swath",
        "8",
        "-o",
        s(&out),
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.exists());
}

#[test]
fn a_truncated_raster_is_refused_naming_the_file() {
    let d = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let bytes = std::fs::read(raster("pyprecag_k-means_3clusters_3rasters_2m.tif"))
        .unwrap_or_else(|e| panic!("{e}"));
    let cut = d.path().join("cut.tif");
    std::fs::write(&cut, &bytes[..bytes.len() / 3]).unwrap_or_else(|e| panic!("{e}"));
    refused(&run(&["fields", s(&cut), "--json"]), &cut, "GeoTIFF");
    let scen = d.path().join("f.json");
    refused(&run(&["import", s(&cut), "-o", s(&scen)]), &cut, "GeoTIFF");
    assert!(!scen.exists(), "nothing written");
}

#[test]
fn a_plain_tiff_without_geokeys_is_refused_naming_the_file() {
    let d = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let plain = d.path().join("plain.tif");
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        let mut enc = tiff::encoder::TiffEncoder::new(&mut buf).unwrap_or_else(|e| panic!("{e}"));
        enc.write_image::<tiff::encoder::colortype::Gray8>(4, 3, &[1u8; 12])
            .unwrap_or_else(|e| panic!("{e}"));
    }
    std::fs::write(&plain, buf.into_inner()).unwrap_or_else(|e| panic!("{e}"));
    refused(&run(&["fields", s(&plain)]), &plain, "no GeoKeyDirectory");
}

/// A zone raster of several separate parts (the k-means map: 12 paddocks)
/// lists every part as a field, the largest first, their areas summing to
/// the data cells'; `import --field N` takes that part, and
/// `--zone-rates` gives each zone value its rate: the value over most of
/// the part the area's rate, another value rate zones, a value of rate 0
/// no-spray zones. Without `--field` the candidates are listed; without
/// `--zone-rates` the zones are only noted.
#[test]
fn every_part_of_a_zone_raster_is_a_field_and_zone_rates_give_their_rates() {
    let d = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let tif = raster("pyprecag_k-means_3clusters_3rasters_2m.tif");
    let o = run(&["fields", s(&tif), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}"));
    let fields = v["fields"].as_array().cloned().unwrap_or_default();
    assert_eq!(fields.len(), 12, "the 12 paddocks");
    let areas: Vec<f64> = fields
        .iter()
        .map(|f| f["area_m2"].as_f64().unwrap_or(0.0))
        .collect();
    assert!(areas.windows(2).all(|w| w[0] >= w[1]), "{areas:?}");
    let total: f64 = areas.iter().sum();
    assert!((total - 488_156.0).abs() < 0.005 * 488_156.0, "{total} m²");
    let scen = d.path().join("f.json");
    let o = run(&["import", s(&tif), "-o", s(&scen)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("12 fields"));
    assert!(!scen.exists());
    let o = run(&["import", s(&tif), "--field", "2", "-o", s(&scen)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&scen).unwrap_or_default())
            .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(sc["area"]["rate_zones"].as_array().map(Vec::len), Some(0));
    assert!(sc["notes"]
        .as_array()
        .into_iter()
        .flatten()
        .any(|n| n.as_str().unwrap_or("").contains("--zone-rates")));
    let o = run(&[
        "import",
        s(&tif),
        "--field",
        "2",
        "--zone-rates",
        "1=40,2=60,3=0",
        "-o",
        s(&scen),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&scen).unwrap_or_default())
            .unwrap_or_else(|e| panic!("{e}"));
    // part 2: value 1 over 6.14 of its 6.94 ha, value 3 over 0.79 ha
    assert_eq!(sc["area"]["rate_l_ha"], 40.0);
    let ns = sc["area"]["no_spray"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    assert!(!ns.is_empty(), "value 3 at 0 L/ha is not sprayed");
    let boundary = sc["field"]["boundary"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    assert!(
        boundary.len() < 326,
        "simplified: {} vertices",
        boundary.len()
    );
    let o = run(&[
        "import",
        s(&tif),
        "--zone-rates",
        "1=forty",
        "--field",
        "2",
        "-o",
        s(&scen),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--zone-rates"));
}
