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
