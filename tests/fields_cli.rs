//! `sprayplan import` and `plan FILE --field` on real farm files, and the
//! bad-input list of issue 18: one line naming the file, exit 2, nothing
//! written.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Output;
mod common;
use common::*;

fn corpus(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/fields")
        .join(p)
}

fn refused(o: &Output, names: &str, what: &str) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains(names), "{err:?} should name {names}");
    assert!(err.contains(what), "{err:?} should say {what}");
}

/// `sprayplan plan FILE --field 1` into `dir`: its report.
fn field_1_report(dir: &Path, file: &Path) -> Value {
    let report = dir.join("r.json");
    let o = run(&[
        "plan",
        s(file),
        "--field",
        "1",
        "-o",
        s(&dir.join("f.waypoints")),
        "--report",
        s(&report),
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(&report).unwrap()).unwrap()
}

fn geodesic_ring_area(ring: &[[f64; 2]]) -> f64 {
    use geo::{GeodesicArea, LineString, Polygon};
    let ls: LineString<f64> = ring.iter().map(|p| (p[0], p[1])).collect();
    Polygon::new(ls, vec![]).geodesic_area_signed().abs()
}

/// The imported field planned as an area job; its .plan geofence is the
/// source polygon (same vertices within 1 cm, same area).
#[test]
fn imported_field_plans_and_its_geofence_is_the_source_polygon() {
    let dir = tempfile::tempdir().unwrap();
    let scen = dir.path().join("f.json");
    let zip = corpus("isoxml/dotnet_MultiFields.zip");
    let o = run(&[
        "import",
        s(&zip),
        "--field",
        "SquareWithTriangleHole",
        "-o",
        s(&scen),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sc: Value = serde_json::from_str(&std::fs::read_to_string(&scen).unwrap()).unwrap();
    assert!(sc["notes"]
        .as_array()
        .unwrap()
        .iter()
        .any(|n| n.as_str().unwrap().contains("hole 1")));
    assert_eq!(
        sc["area"]["no_spray"].as_array().unwrap().len(),
        1,
        "the triangular hole"
    );
    let plan = dir.path().join("f.plan");
    let o = run(&[
        "plan",
        s(&scen),
        "-o",
        s(&dir.path().join("f.waypoints")),
        "--plan",
        s(&plan),
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let p: Value = serde_json::from_str(&std::fs::read_to_string(&plan).unwrap()).unwrap();
    // The source polygon, read back by `fields`.
    let f = run(&["fields", s(&zip), "--json"]);
    let fj: Value = serde_json::from_slice(&f.stdout).unwrap();
    let src = fj["fields"]
        .as_array()
        .unwrap()
        .iter()
        .find(|x| x["name"] == "SquareWithTriangleHole")
        .unwrap();
    let boundary: Vec<[f64; 2]> = sc["field"]["boundary"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| [v[0].as_f64().unwrap(), v[1].as_f64().unwrap()])
        .collect();
    assert_eq!(
        boundary.len() as u64,
        src["outer_vertices"].as_u64().unwrap()
    );
    let fence = p["geoFence"]["polygons"]
        .as_array()
        .unwrap()
        .iter()
        .find(|g| g["inclusion"] == Value::Bool(true))
        .expect("an inclusion fence");
    let fence_ll: Vec<[f64; 2]> = fence["polygon"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| [v[1].as_f64().unwrap(), v[0].as_f64().unwrap()])
        .collect();
    assert_eq!(fence_ll.len(), boundary.len());
    for b in &boundary {
        let near = fence_ll.iter().any(|q| {
            let dn = (q[1] - b[1]) * 111_320.0;
            let de = (q[0] - b[0]) * 111_320.0 * b[1].to_radians().cos();
            dn.hypot(de) < 0.01
        });
        assert!(
            near,
            "boundary vertex {b:?} is not a fence vertex within 1 cm"
        );
    }
    let a = geodesic_ring_area(&fence_ll);
    let outer_only = geodesic_ring_area(&boundary);
    assert!((a - outer_only).abs() < 1e-3 * outer_only);
}

/// Every field under 100 ha with a boundary, from every kind of file,
/// imports and plans as an area job (the plan runs every area check
/// before it writes a mission).
#[test]
fn every_corpus_field_under_100_ha_imports_and_plans() {
    let dir = tempfile::tempdir().unwrap();
    let files = [
        "isoxml/dotnet_MultiFields.zip",
        "isoxml/josephinum_v4_farmdok_fertilizer_map_2/TASKDATA.XML",
        "isoxml/josephinum_v3_geobird_guidance_v3-3/TASKDATA.XML",
        "isoxml/isoxmlviz_example-gpn-cut/example-gpn-cut.xml",
        "isoxml/agopengps_test_v4/TASKDATA.xml",
        "kml/qgc_PolygonGood.kml",
        "shp/pyprecag_area1_onebox_94mga54/area1_onebox_94mga54.shp",
        "shp/qgc_SarahsFarm/Sarah's Farm.shp",
        "poly/ardupilot_fence-in-middle-of-nowhere.txt",
        "qgc-plan/mavsdk_qgroundcontrol_sample_with_survey_missing_items.plan",
    ];
    let mut planned = 0;
    let mut failures = vec![];
    for file in files {
        let path = corpus(file);
        let f = run(&["fields", s(&path), "--json"]);
        let fj: Value = serde_json::from_slice(&f.stdout).unwrap_or_else(|_| panic!("{file}"));
        for (i, fld) in fj["fields"].as_array().unwrap().iter().enumerate() {
            let Some(a) = fld["area_m2"].as_f64() else {
                continue;
            };
            if a >= 1e6 || !fld["exclusions"].as_array().unwrap().is_empty() {
                continue;
            }
            let n = (i + 1).to_string();
            let out = dir.path().join(format!("{planned}.waypoints"));
            let o = run(&[
                "plan",
                s(&path),
                "--field",
                &n,
                "--swath",
                "8",
                "-o",
                s(&out),
                "-q",
            ]);
            if o.status.success() && out.exists() {
                planned += 1;
            } else {
                failures.push(format!(
                    "{file} field {n}: {}",
                    String::from_utf8_lossy(&o.stderr).trim()
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(planned >= 15, "only {planned} fields planned");
}

#[test]
fn bad_farm_files_are_refused_with_one_line_and_nothing_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.json");
    let imp = |file: &Path, extra: &[&str]| {
        let mut a = vec!["import", s(file), "-o", s(&out)];
        a.extend_from_slice(extra);
        run(&a)
    };
    // invalid XML
    refused(
        &imp(&corpus("kml/qgc_PolygonBadXml.kml"), &[]),
        "qgc_PolygonBadXml.kml",
        "invalid XML at line 1",
    );
    // a corrupt or truncated zip
    let zip = std::fs::read(corpus("isoxml/isoxmljs_test1.zip")).unwrap();
    let cut = dir.path().join("cut.zip");
    std::fs::write(&cut, &zip[..zip.len() / 2]).unwrap();
    refused(&imp(&cut, &[]), "cut.zip", "corrupt or truncated zip");
    // a missing external file, a missing grid, a grid of the wrong length
    refused(
        &imp(
            &corpus("isoxml/dotnet_ExternalFiles_MissingExternals/TASKDATA.XML"),
            &[],
        ),
        "MissingExternals/TASKDATA.XML",
        "external file `CTR00001.XML` is missing",
    );
    refused(
        &imp(&corpus("isoxml/isoxmljs_grid-without-binary.zip"), &[]),
        "grid-without-binary.zip",
        "GRD00001.BIN` is missing",
    );
    refused(
        &imp(
            &corpus("isoxml/dotnet_Grid_Type1_Invalid/TASKDATA.XML"),
            &[],
        ),
        "GRD00001.bin",
        "grid of the wrong length",
    );
    // a self-intersecting ring that cannot be repaired: a figure of eight
    // (its loops hold half the area)
    let other = tempfile::tempdir().unwrap();
    let eight = other.path().join("eight.kml");
    std::fs::write(
        &eight,
        "<kml><Placemark><name>eight</name><Polygon><outerBoundaryIs><LinearRing><coordinates>\
         8.0,47.0 8.002,47.002 8.002,47.0 8.0,47.002 8.0,47.0\
         </coordinates></LinearRing></outerBoundaryIs></Polygon></Placemark></kml>",
    )
    .unwrap();
    refused(&imp(&eight, &[]), "eight.kml", "crosses itself");
    // one that crosses itself in a small loop where it closes is repaired, noted
    let ok = other.path().join("repaired.json");
    let tm = corpus("kml/agopengps_TestMachine_Field.kml");
    let o = run(&["import", s(&tm), "-o", s(&ok)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout)
        .contains("crosses itself (edges 3 and 1278): its loops of 6.1 m² cut off"));
    // coordinates outside WGS84 after the .prj
    refused(
        &imp(&corpus("shp/qgc_Utilities_Geo_polygon/polygon.shp"), &[]),
        "polygon.shp",
        "outside WGS84 after the .prj",
    );
    // no field in the file
    refused(
        &imp(&corpus("isoxml/josephinum_v3_empty/TASKDATA.XML"), &[]),
        "josephinum_v3_empty",
        "no field in the file",
    );
    // --field matching none or several, with the candidates
    let multi = corpus("isoxml/dotnet_Another-single-ACP.zip");
    let o = imp(&multi, &["--field", "nope"]);
    refused(&o, "Another-single-ACP.zip", "matches no field");
    assert!(String::from_utf8_lossy(&o.stderr).contains("\"Germany\""));
    let o = imp(&multi, &["--field", "25.77ha with holes"]);
    refused(&o, "Another-single-ACP.zip", "matches 2 fields");
    // obstacles need a height
    refused(
        &imp(&multi, &["--field", "Germany"]),
        "Germany",
        "--obstacle-height",
    );
    assert!(!out.exists(), "nothing is written on bad input");
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        1,
        "only the cut zip"
    );
}

/// An ISOXML prescription in L/ha (a type-2 grid of 0, 49 and 300 L/ha
/// over 1.2 x 0.8 m cells) imports with the 49 L/ha that covers most of the
/// field as the area's rate and one rate zone per connected spot of
/// 300 L/ha (not one per cell), inside the field, with few vertices; the
/// TZNs without an outline said in the notes; `plan FILE --field` sprays
/// each zone at its rate (the speed for the 6 L/min pump), litres per
/// zone its hectares times its rate.
#[test]
fn an_isoxml_prescription_in_l_ha_becomes_rate_zones_and_plans() {
    let dir = tempfile::tempdir().unwrap();
    let td = corpus("isoxml/josephinum_v3_grid_type_2/TASKDATA.XML");
    let scen = dir.path().join("f.json");
    let o = run(&["import", s(&td), "-o", s(&scen)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sc: Value = serde_json::from_str(&std::fs::read_to_string(&scen).unwrap()).unwrap();
    assert_eq!(
        sc["area"]["rate_l_ha"], 49.0,
        "the rate over most of the field"
    );
    let zones = sc["area"]["rate_zones"].as_array().unwrap();
    let mut rates: Vec<f64> = zones
        .iter()
        .map(|z| z["rate_l_ha"].as_f64().unwrap())
        .collect();
    rates.sort_by(f64::total_cmp);
    rates.dedup();
    assert_eq!(rates, vec![300.0]);
    // the 300 L/ha cells make 43 separate spots (cells touching only at a
    // corner apart): one zone each, at most
    assert!(
        !zones.is_empty() && zones.len() <= 43,
        "{} zones",
        zones.len()
    );
    let vertices: usize = zones
        .iter()
        .map(|z| z["polygon"].as_array().unwrap().len())
        .sum();
    assert!(vertices <= 8 * zones.len(), "{vertices} vertices");
    // every zone inside the field: its vertices inside or on the boundary
    let boundary: Vec<[f64; 2]> = serde_json::from_value(sc["field"]["boundary"].clone()).unwrap();
    let ls: geo::LineString<f64> = boundary.iter().map(|p| (p[0], p[1])).collect();
    let field = geo::Polygon::new(ls, vec![]);
    for z in zones {
        let ring: Vec<[f64; 2]> = serde_json::from_value(z["polygon"].clone()).unwrap();
        for p in ring {
            use geo::{Distance, Euclidean, Intersects};
            let pt = geo::Point::new(p[0], p[1]);
            assert!(
                // within 1 cm (1e-7 degrees), the scenario's tolerance
                field.intersects(&pt) || Euclidean.distance(&pt, &field) < 1e-7,
                "{} vertex {p:?} outside the field",
                z["id"]
            );
        }
    }
    let notes = sc["notes"].as_array().unwrap();
    let said = |what: &str| notes.iter().any(|n| n.as_str().unwrap().contains(what));
    assert!(said("(0 L/ha): no outline"), "{notes:?}");
    assert!(said("the prescription's 49 L/ha covers"), "{notes:?}");
    // --rate keeps the operator's rate outside the zones: 49 L/ha becomes zones too
    let o = run(&["import", s(&td), "--rate", "20", "-o", s(&scen)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sc: Value = serde_json::from_str(&std::fs::read_to_string(&scen).unwrap()).unwrap();
    assert_eq!(sc["area"]["rate_l_ha"], 20.0);
    let zones = sc["area"]["rate_zones"].as_array().unwrap();
    assert!(zones.iter().any(|z| z["rate_l_ha"] == 49.0));
    assert!(zones.iter().any(|z| z["rate_l_ha"] == 300.0));
    let r = field_1_report(dir.path(), &td);
    assert_eq!(r["area"]["rate_method"], "speed");
    let figs = r["area"]["rate_zones"].as_array().unwrap();
    for rate in [49.0, 300.0] {
        let of: Vec<&Value> = figs
            .iter()
            .filter(|z| z["rate_l_ha"].as_f64() == Some(rate))
            .collect();
        let ha: f64 = of.iter().map(|z| z["ha"].as_f64().unwrap()).sum();
        let litres: f64 = of.iter().map(|z| z["litres"].as_f64().unwrap()).sum();
        assert!(ha > 0.0, "{rate} L/ha sprayed somewhere");
        assert!(
            (litres - ha * rate).abs() <= 0.01 * litres + 0.01,
            "{litres} L on {ha} ha at {rate}"
        );
        // 6 L/min over a 5 m swath lays `rate` at 6 / 60 / (rate / 1e4 * 5) m/s
        let v = 6.0 / 60.0 / (rate / 1e4 * 5.0);
        assert!(of
            .iter()
            .all(|z| (z["speed_m_s"].as_f64().unwrap() - v).abs() < 0.01));
    }
}

/// A TASKDATA.XML with one square partfield (about 200 x 200 m) and a
/// task whose type-1 grid (10 m cells, a TZN code per cell) gives code 1
/// (30 L/ha) to the west third, code 2 (60 L/ha) to the rest, and code 3
/// (0 L/ha) to a 40 x 40 m block in the east.
fn grid_type_1_taskdata(dir: &Path) -> PathBuf {
    let (lat0, lon0) = (48.0_f64, 15.0_f64);
    let (dlat, dlon) = (
        10.0 / 111_320.0,
        10.0 / (111_320.0 * lat0.to_radians().cos()),
    );
    let (cols, rows) = (20usize, 20usize);
    let mut bin = vec![];
    for r in 0..rows {
        for c in 0..cols {
            let code: u8 = if c < 7 {
                1
            } else if (12..16).contains(&c) && (8..12).contains(&r) {
                3
            } else {
                2
            };
            bin.push(code);
        }
    }
    std::fs::write(dir.join("GRD00001.BIN"), &bin).unwrap();
    let pnt = |la: f64, lo: f64| format!("<PNT A=\"2\" C=\"{la}\" D=\"{lo}\"/>");
    // the boundary 1 m inside the grid
    let (m_lat, m_lon) = (dlat / 10.0, dlon / 10.0);
    let (s_, w, n, e) = (
        lat0 + m_lat,
        lon0 + m_lon,
        lat0 + rows as f64 * dlat - m_lat,
        lon0 + cols as f64 * dlon - m_lon,
    );
    let ring = [pnt(s_, w), pnt(s_, e), pnt(n, e), pnt(n, w), pnt(s_, w)].join("");
    let xml = format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<ISO11783_TaskData VersionMajor="4" VersionMinor="2" DataTransferOrigin="1">
<PFD A="PFD1" C="Grid field" D="40000"><PLN A="1"><LSG A="1">{ring}</LSG></PLN></PFD>
<TSK A="TSK1" B="spray" E="PFD1" G="1">
<TZN A="1"><PDV A="0001" B="300000"/></TZN>
<TZN A="2"><PDV A="0001" B="600000"/></TZN>
<TZN A="3"><PDV A="0001" B="0"/></TZN>
<GRD A="{lat0}" B="{lon0}" C="{dlat}" D="{dlon}" E="{cols}" F="{rows}" G="GRD00001" H="{}" I="1"/>
</TSK>
</ISO11783_TaskData>
"#,
        cols * rows
    );
    let td = dir.join("TASKDATA.XML");
    std::fs::write(&td, xml).unwrap();
    td
}

/// A type-1 grid (a treatment-zone code per cell) imports as rate zones:
/// the cells of one code merged into one zone per connected region, the
/// 0 L/ha block a no-spray zone (said in the notes), the rate over most of
/// the field the area's; the job plans and sprays nothing in the block.
#[test]
fn an_isoxml_type_1_grid_becomes_one_zone_per_region_and_a_no_spray_block() {
    let dir = tempfile::tempdir().unwrap();
    let td = grid_type_1_taskdata(dir.path());
    let scen = dir.path().join("f.json");
    let o = run(&["import", s(&td), "-o", s(&scen)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sc: Value = serde_json::from_str(&std::fs::read_to_string(&scen).unwrap()).unwrap();
    assert_eq!(
        sc["area"]["rate_l_ha"], 60.0,
        "code 2 covers most of the field"
    );
    let zones = sc["area"]["rate_zones"].as_array().unwrap();
    assert_eq!(zones.len(), 1, "{zones:?}");
    assert_eq!(zones[0]["rate_l_ha"], 30.0);
    assert_eq!(
        zones[0]["polygon"].as_array().unwrap().len(),
        4,
        "one rectangle"
    );
    let ns = sc["area"]["no_spray"].as_array().unwrap();
    assert_eq!(ns.len(), 1, "{ns:?}");
    let ring: Vec<[f64; 2]> = serde_json::from_value(ns[0]["polygon"].clone()).unwrap();
    let a = geodesic_ring_area(&ring);
    assert!((a - 1600.0).abs() < 20.0, "the 40 x 40 m block: {a} m²");
    let notes = sc["notes"].as_array().unwrap();
    assert!(
        notes
            .iter()
            .any(|n| n.as_str().unwrap().contains("(a rate of 0: not sprayed)")),
        "{notes:?}"
    );
    // with --rate both codes are zones, each one region
    let o = run(&["import", s(&td), "--rate", "45", "-o", s(&scen)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sc: Value = serde_json::from_str(&std::fs::read_to_string(&scen).unwrap()).unwrap();
    let zones = sc["area"]["rate_zones"].as_array().unwrap();
    let n_of = |r: f64| zones.iter().filter(|z| z["rate_l_ha"] == r).count();
    // the 60 L/ha region has the block as a hole: cut into the fewest rings
    assert_eq!(n_of(30.0), 1, "{zones:?}");
    assert!((1..=3).contains(&n_of(60.0)), "{zones:?}");
    let r = field_1_report(dir.path(), &td);
    let figs = r["area"]["rate_zones"].as_array().unwrap();
    assert!(figs
        .iter()
        .any(|z| z["rate_l_ha"] == 30.0 && z["ha"].as_f64().unwrap() > 0.5));
    // nothing sprayed in the block: the sprayable region is the field less it
    let sprayable = r["area"]["sprayable_ha"].as_f64().unwrap();
    let boundary: Vec<[f64; 2]> = serde_json::from_value(sc["field"]["boundary"].clone()).unwrap();
    let field_ha = geodesic_ring_area(&boundary) / 1e4;
    assert_eq!(r["area"]["forbidden_m2"], 0.0);
    assert!(
        field_ha - sprayable > 0.15,
        "{field_ha} ha field, {sprayable} ha sprayable"
    );
}

/// A TASKDATA.XML with one partfield about 100 x 100 m and a task whose
/// treatment-zone polygons give `west` L/ha to its west 40 m and `east`
/// L/ha to its east 40 m (the area's rate in between).
fn two_zone_taskdata(dir: &Path, west: f64, east: f64) -> PathBuf {
    let (lat0, lon0) = (48.0f64, 16.0f64);
    let dlat = 1.0 / 111_200.0;
    let dlon = 1.0 / (111_320.0 * lat0.to_radians().cos());
    let pnt = |x: f64, y: f64| {
        format!(
            "<PNT A=\"2\" C=\"{}\" D=\"{}\"/>",
            lat0 + y * dlat,
            lon0 + x * dlon
        )
    };
    let rect = |x0: f64, x1: f64| {
        [
            pnt(x0, 0.0),
            pnt(x1, 0.0),
            pnt(x1, 100.0),
            pnt(x0, 100.0),
            pnt(x0, 0.0),
        ]
        .join("")
    };
    let rate = |r: f64| (r * 1e4).round() as i64;
    let xml = format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<ISO11783_TaskData VersionMajor="4" VersionMinor="2" DataTransferOrigin="1">
<PFD A="PFD1" C="Two zones" D="10000"><PLN A="1"><LSG A="1">{}</LSG></PLN></PFD>
<TSK A="TSK1" B="spray" E="PFD1" G="1">
<TZN A="1"><PDV A="0001" B="{}"/><PLN A="2"><LSG A="1">{}</LSG></PLN></TZN>
<TZN A="2"><PDV A="0001" B="{}"/><PLN A="2"><LSG A="1">{}</LSG></PLN></TZN>
</TSK>
</ISO11783_TaskData>
"#,
        rect(0.0, 100.0),
        rate(west),
        rect(0.0, 40.0),
        rate(east),
        rect(60.0, 100.0)
    );
    let td = dir.join("TASKDATA.XML");
    std::fs::write(&td, xml).unwrap();
    td
}

/// A prescription of 19 and 21 L/ha beside the default 20 L/ha needs more
/// than 10 m/s from the 6 L/min pump: without `--flow-lpm` the import
/// takes the flow that gives 20 L/ha at 5 m/s (3 L/min, noted) and the job
/// plans, each zone at its speed; with `--flow-lpm 6` it is refused naming
/// the zone. Rates 0.03 and 20 L/ha (667× apart, the speeds 20×) cannot
/// be flown by any flow: refused in one line saying so, nothing written.
#[test]
fn an_imported_prescription_gets_a_flow_that_gives_its_rates_or_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let td = two_zone_taskdata(dir.path(), 19.0, 21.0);
    let scen = dir.path().join("f.json");
    let o = run(&["import", s(&td), "-o", s(&scen)]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sc: Value = serde_json::from_str(&std::fs::read_to_string(&scen).unwrap()).unwrap();
    assert_eq!(sc["area"]["rate_l_ha"], 20.0);
    assert_eq!(sc["vehicle"]["flow_lpm"], 3.0);
    let notes = sc["notes"].as_array().unwrap();
    assert!(
        notes.iter().any(|n| n
            .as_str()
            .unwrap()
            .starts_with("pump flow 3 L/min (no --flow-lpm")),
        "{notes:?}"
    );
    let r = field_1_report(dir.path(), &td);
    for z in r["area"]["rate_zones"].as_array().unwrap() {
        let rate = z["rate_l_ha"].as_f64().unwrap();
        let v = 3.0 / 60.0 / (rate / 1e4 * 5.0);
        assert!((z["speed_m_s"].as_f64().unwrap() - v).abs() < 0.01, "{z}");
    }
    // a field whose rates the 6 L/min pump gives keeps 6 L/min, not noted
    let keep = dir.path().join("keep");
    std::fs::create_dir_all(&keep).unwrap();
    let o = run(&[
        "import",
        s(&two_zone_taskdata(&keep, 30.0, 40.0)),
        "-o",
        s(&scen),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let sc: Value = serde_json::from_str(&std::fs::read_to_string(&scen).unwrap()).unwrap();
    assert_eq!(sc["vehicle"]["flow_lpm"], 6.0);
    assert!(!String::from_utf8_lossy(&o.stdout).contains("pump flow"));
    let out = dir.path().join("g.json");
    let o = run(&["import", s(&td), "--flow-lpm", "6", "-o", s(&out)]);
    refused(&o, "rate-19", "needs a spraying speed of 10.526 m/s");
    assert!(!out.exists());
    let bad = dir.path().join("bad");
    std::fs::create_dir_all(&bad).unwrap();
    let td = two_zone_taskdata(&bad, 0.03, 0.04);
    for cmd in ["import", "plan"] {
        let o = run(&[cmd, s(&td), "-o", s(&out)]);
        refused(
            &o,
            "field PFD1 (\"Two zones\") prescription",
            "cannot be flown",
        );
        assert!(!out.exists());
    }
}
