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

/// A float32 rate raster written here: 60 × 40 cells of 2 m in UTM 33N
/// (EPSG:32633), nodata (-9999) in a 3-cell border, the rest a smooth
/// 25..55 L/ha field with ±1 L/ha of seeded noise (every cell its own
/// value: no zone map).
fn continuous_rate_tif(path: &Path) -> Vec<f32> {
    use tiff::encoder::{colortype, TiffEncoder};
    use tiff::tags::Tag;
    let (w, h) = (60u32, 40u32);
    let mut seed: u64 = 7;
    let mut noise = || {
        seed = seed
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((seed >> 33) as f64 / (1u64 << 31) as f64) * 2.0 - 1.0
    };
    let mut v = Vec::with_capacity((w * h) as usize);
    for r in 0..h {
        for c in 0..w {
            let border = r < 3 || c < 3 || r >= h - 3 || c >= w - 3;
            let (x, y) = (f64::from(c) * 2.0, f64::from(r) * 2.0);
            let rate = 40.0 + 10.0 * (x / 25.0).sin() + 5.0 * (y / 18.0).cos() + noise();
            v.push(if border { -9999.0 } else { rate as f32 });
        }
    }
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        let mut enc = TiffEncoder::new(&mut buf).unwrap_or_else(|e| panic!("{e}"));
        let mut img = enc
            .new_image::<colortype::Gray32Float>(w, h)
            .unwrap_or_else(|e| panic!("{e}"));
        let keys: [u16; 16] = [1, 1, 0, 3, 1024, 0, 1, 1, 1025, 0, 1, 1, 3072, 0, 1, 32633];
        let scale = [2.0f64, 2.0, 0.0];
        let tie = [0.0f64, 0.0, 0.0, 500_000.0, 5_300_000.0, 0.0];
        img.encoder()
            .write_tag(Tag::GeoKeyDirectoryTag, &keys[..])
            .unwrap_or_else(|e| panic!("{e}"));
        img.encoder()
            .write_tag(Tag::ModelPixelScaleTag, &scale[..])
            .unwrap_or_else(|e| panic!("{e}"));
        img.encoder()
            .write_tag(Tag::ModelTiepointTag, &tie[..])
            .unwrap_or_else(|e| panic!("{e}"));
        img.encoder()
            .write_tag(Tag::GdalNodata, "-9999")
            .unwrap_or_else(|e| panic!("{e}"));
        img.write_data(&v[..]).unwrap_or_else(|e| panic!("{e}"));
    }
    std::fs::write(path, buf.into_inner()).unwrap_or_else(|e| panic!("{e}"));
    v
}

/// A continuous rate raster (more values than a zone map holds) lists its
/// outline only; read as rates (`--rate-step`, or `--zone-rates L/ha` with
/// the default step) its values are classed into zones in L/ha whose
/// litres (rate × area) are the raster's own within 1 %, a bounded number
/// of them, every choice noted; `import` writes the classes' regions as
/// rate zones (each at least four swath squares before simplifying), the
/// same bytes every time, and the job plans.
#[test]
fn a_continuous_rate_raster_is_classed_into_rate_zones_keeping_its_litres() {
    let d = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let tif = d.path().join("rates.tif");
    let values = continuous_rate_tif(&tif);
    let fields = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec!["fields", s(&tif), "--json"];
        args.extend_from_slice(extra);
        serde_json::from_str(&ok(run(&args))).unwrap_or_else(|e| panic!("{e}"))
    };
    let plain = fields(&[]);
    assert_eq!(
        plain["fields"][0]["zones"].as_array().map(Vec::len),
        Some(0)
    );
    let cells: Vec<f64> = values
        .iter()
        .filter(|v| **v > -9000.0)
        .map(|v| f64::from(*v))
        .collect();
    let area = plain["fields"][0]["area_m2"].as_f64().unwrap_or(0.0);
    let cell_m2 = area / cells.len() as f64;
    let integral: f64 = cells.iter().sum::<f64>() * cell_m2;
    for (step, most) in [("auto", 9), ("5", 8), ("2", 17)] {
        let j = fields(&["--rate-step", step]);
        let zones = j["fields"][0]["zones"]
            .as_array()
            .cloned()
            .unwrap_or_default();
        assert!(
            zones.len() >= 2 && zones.len() <= most,
            "step {step}: {} zones",
            zones.len()
        );
        assert!(zones.iter().all(|z| z["unit"] == "L/ha"), "{zones:?}");
        let litres: f64 = zones
            .iter()
            .map(|z| z["rate"].as_f64().unwrap_or(0.0) * z["area_m2"].as_f64().unwrap_or(0.0))
            .sum();
        assert!(
            (litres - integral).abs() <= 0.01 * integral,
            "step {step}: zones {litres}, raster {integral}"
        );
        let notes = j["notes"].to_string();
        assert!(notes.contains("classed by rounding to a"), "{notes}");
        assert!(notes.contains("area-weighted mean"), "{notes}");
    }
    let scen = d.path().join("a.json");
    let again = d.path().join("b.json");
    for out in [&scen, &again] {
        ok(run(&[
            "import",
            s(&tif),
            "--zone-rates",
            "L/ha",
            "-o",
            s(out),
        ]));
    }
    let text = std::fs::read_to_string(&scen).unwrap_or_default();
    assert_eq!(
        text,
        std::fs::read_to_string(&again).unwrap_or_default(),
        "deterministic"
    );
    let sc: serde_json::Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}"));
    let zones = sc["area"]["rate_zones"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    // 8736 m² of data cells in regions of at least 100 m²
    assert!(
        !zones.is_empty() && zones.len() <= 87,
        "{} rate zones",
        zones.len()
    );
    assert!(sc["notes"]
        .to_string()
        .contains("classed by rounding to a 5 L/ha step"));
    let report = d.path().join("r.json");
    ok(run(&[
        "plan",
        s(&scen),
        "-o",
        s(&d.path().join("m.waypoints")),
        "--report",
        s(&report),
        "-q",
    ]));
}
