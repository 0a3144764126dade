//! DEM readers: GeoTIFFs written here (each CRS, nodata, pixel-is-point) and
//! SRTM tiles read back; bilinear heights against hand-computed cells.

use std::io::Cursor;

use tiff::encoder::{colortype, TiffEncoder};
use tiff::tags::Tag;

use super::*;

/// GeoKey directory: version 1.1.0, then (key, location 0, count 1, value).
fn keys(entries: &[(u16, u16)]) -> Vec<u16> {
    let mut k = vec![1, 1, 0, entries.len() as u16];
    for &(id, v) in entries {
        k.extend_from_slice(&[id, 0, 1, v]);
    }
    k
}

fn geographic() -> Vec<u16> {
    keys(&[(1024, 2), (1025, 1), (2048, 4326)])
}

fn projected(epsg: u16, raster: u16) -> Vec<u16> {
    keys(&[(1024, 1), (1025, raster), (3072, epsg)])
}

macro_rules! tiff_bytes {
    ($ct:ty, $w:expr, $h:expr, $data:expr, $keys:expr, $scale:expr, $tie:expr, $nodata:expr) => {{
        let mut buf = Cursor::new(Vec::new());
        {
            let mut enc = TiffEncoder::new(&mut buf).unwrap();
            let mut img = enc.new_image::<$ct>($w, $h).unwrap();
            let keys: Vec<u16> = $keys;
            let scale: [f64; 3] = $scale;
            let tie: [f64; 6] = $tie;
            img.encoder()
                .write_tag(Tag::GeoKeyDirectoryTag, &keys[..])
                .unwrap();
            img.encoder()
                .write_tag(Tag::ModelPixelScaleTag, &scale[..])
                .unwrap();
            img.encoder()
                .write_tag(Tag::ModelTiepointTag, &tie[..])
                .unwrap();
            let nodata: Option<&str> = $nodata;
            if let Some(n) = nodata {
                img.encoder().write_tag(Tag::GdalNodata, n).unwrap();
            }
            img.write_data(&$data[..]).unwrap();
        }
        buf.into_inner()
    }};
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

#[test]
fn geographic_float_pixel_is_area_with_nodata_round_trips() {
    // 4 × 3 cells of 0.001°, the corner of cell (0, 0) at 6.000 E 46.003 N:
    // centres at 6.0005 + 0.001 c, 46.0025 - 0.001 r
    let z: [f32; 12] = [
        100.0, 101.0, 103.0, 106.0, //
        102.0, 104.0, -9999.0, 110.0, //
        104.5, 107.0, 111.0, 116.0,
    ];
    let bytes = tiff_bytes!(
        colortype::Gray32Float,
        4,
        3,
        z,
        geographic(),
        [0.001, 0.001, 0.0],
        [0.0, 0.0, 0.0, 6.0, 46.003, 0.0],
        Some("-9999")
    );
    let dem = Dem::from_bytes("field.tif", &bytes).unwrap();
    assert_eq!(dem.crs(), Crs::Geographic);
    // cell centres read back exactly
    assert_eq!(dem.elevation(46.0025, 6.0005), Some(100.0));
    assert!(close(dem.elevation(46.0015, 6.0035).unwrap(), 110.0, 1e-6));
    // half way between the centres of (0,0), (1,0), (0,1), (1,1):
    // (100 + 101 + 102 + 104) / 4 = 101.75
    assert!(close(dem.elevation(46.0020, 6.0010).unwrap(), 101.75, 1e-6));
    // a quarter along x and three quarters down between rows 1 and 2 in
    // columns 0..1: top 102 + 0.25·2 = 102.5, bottom 104.5 + 0.25·2.5 = 105.125,
    // 102.5 + 0.75·2.625 = 104.46875
    assert!(close(
        dem.elevation(46.0015 - 0.00075, 6.0005 + 0.00025).unwrap(),
        104.46875,
        1e-6
    ));
    // the nodata cell poisons the four squares around it, but not the
    // centres of its neighbours
    assert_eq!(dem.elevation(46.0015, 6.0025), None);
    assert_eq!(dem.elevation(46.0020, 6.0030), None);
    assert_eq!(dem.elevation(46.0018, 6.0022), None);
    assert!(close(dem.elevation(46.0025, 6.0025).unwrap(), 103.0, 1e-6));
    // beyond the outer cell centres: none, and how far
    assert_eq!(dem.elevation(46.0025, 6.0001), None);
    let out = dem.outside_by_m(46.0025, 6.0001).unwrap();
    // 0.0004° of longitude at 46° N is about 30.9 m
    assert!(close(out, 30.9, 0.3), "{out}");
    assert_eq!(dem.outside_by_m(46.002, 6.001), None);
}

#[test]
fn utm_north_int16_pixel_is_point_round_trips() {
    // zone 31 N around its central meridian (3° E) at 45° N, where the UTM
    // northing is 4 982 950.4 m (the meridian arc × 0.9996) and the easting
    // 500 000 m exactly. A plane z = 200 + 0.01·(E - 499 900) + 0.02·(N - n0)
    // is reproduced exactly by bilinear interpolation.
    let n_top = 4_983_000.0;
    let (w, h) = (21usize, 11usize);
    let mut z = vec![0i16; w * h];
    for r in 0..h {
        for c in 0..w {
            let e = 499_900.0 + 10.0 * c as f64;
            let n = n_top - 10.0 * r as f64;
            z[r * w + c] = (200.0 + 0.1 * (e - 499_900.0) + 0.2 * (n - (n_top - 100.0))) as i16;
        }
    }
    // pixel-is-point: the tie point is the centre of cell (0, 0)
    let bytes = tiff_bytes!(
        colortype::GrayI16,
        w as u32,
        h as u32,
        z,
        projected(32631, 2),
        [10.0, 10.0, 0.0],
        [0.0, 0.0, 0.0, 499_900.0, n_top, 0.0],
        None
    );
    let dem = Dem::from_bytes("utm.TIFF", &bytes).unwrap();
    assert_eq!(
        dem.crs(),
        Crs::Utm {
            zone: 31,
            north: true
        }
    );
    assert_eq!(dem.crs().epsg(), 32631);
    let (e, n) = dem.crs().project(45.0, 3.0);
    assert!(close(e, 500_000.0, 1e-6), "{e}");
    assert!(close(n, 4_982_950.4, 0.5), "{n}");
    let want = 200.0 + 0.1 * (e - 499_900.0) + 0.2 * (n - (n_top - 100.0));
    assert!(close(dem.elevation(45.0, 3.0).unwrap(), want, 1e-3));
    // were it read as pixel-is-area, every cell would sit 5 m east and 5 m
    // south: 0.1·5 - 0.2·5 = 0.5 m off
    assert!(!close(dem.elevation(45.0, 3.0).unwrap(), want - 0.5, 0.1));
}

#[test]
fn utm_south_uint16_pixel_is_area_round_trips() {
    // zone 56 S (EPSG:32756) at 33.9° S 153° E (its central meridian)
    let (e0, n0) = Crs::Utm {
        zone: 56,
        north: false,
    }
    .project(-33.9, 153.0);
    assert!(close(e0, 500_000.0, 1e-6));
    assert!(n0 > 6_000_000.0 && n0 < 7_000_000.0, "{n0}");
    let corner_e = (e0 - 50.0).floor();
    let corner_n = (n0 + 50.0).floor();
    let (w, h) = (10usize, 10usize);
    let z: Vec<u16> = (0..w * h).map(|i| 300 + (i % w) as u16 * 2).collect();
    let bytes = tiff_bytes!(
        colortype::Gray16,
        w as u32,
        h as u32,
        z,
        projected(32756, 1),
        [10.0, 10.0, 0.0],
        [0.0, 0.0, 0.0, corner_e, corner_n, 0.0],
        None
    );
    let dem = Dem::from_bytes("south.tif", &bytes).unwrap();
    // pixel-is-area: column c's centre is at corner_e + 10 c + 5; z rises
    // 2 m per column, so z = 300 + 2 (e - corner_e - 5) / 10
    let want = 300.0 + 0.2 * (e0 - corner_e - 5.0);
    assert!(close(dem.elevation(-33.9, 153.0).unwrap(), want, 1e-6));
}

#[test]
fn srtm_tiles_are_located_by_name() {
    let n = 1201usize;
    let mut z = vec![0i16; n * n];
    z[0] = 1000; // north-west corner: 46 N 6 E
    z[n - 1] = 2000; // north-east: 46 N 7 E
    z[(n - 1) * n] = 3000; // south-west: 45 N 6 E
    z[1] = 1100;
    z[n] = -32768; // a void below the north-west corner
    let bytes: Vec<u8> = z.iter().flat_map(|v| v.to_be_bytes()).collect();
    let dem = Dem::from_bytes("tiles/N45E006.hgt", &bytes).unwrap();
    assert_eq!(dem.cell(0, 1), None);
    assert!(close(dem.elevation(46.0, 6.0).unwrap(), 1000.0, 1e-6));
    assert_eq!(dem.cell(0, 0), Some(1000.0));
    assert!(close(dem.elevation(46.0, 7.0).unwrap(), 2000.0, 1e-6));
    assert!(close(dem.elevation(45.0, 6.0).unwrap(), 3000.0, 1e-6));
    // a 3″ step is 1/1200°; half way along the top edge between 1000 and
    // 1100, then into the square that holds the void
    assert!(close(
        dem.elevation(46.0, 6.0 + 0.5 / 1200.0).unwrap(),
        1050.0,
        1e-6
    ));
    assert_eq!(dem.elevation(46.0 - 0.1 / 1200.0, 6.0 + 0.5 / 1200.0), None);
    // one step further east, row 0 to 1 between 1100 → 0 and 0 → 0
    let v = dem
        .elevation(46.0 - 0.5 / 1200.0, 6.0 + 1.5 / 1200.0)
        .unwrap();
    assert!(close(v, (1100.0 + 0.0 + 0.0 + 0.0) / 4.0, 1e-6), "{v}");
    assert_eq!(dem.elevation(44.99, 6.5), None);

    // south / west names
    let flat: Vec<u8> = vec![0u8; 2 * n * n];
    let sw = Dem::from_bytes("S34W059.HGT", &flat).unwrap();
    assert_eq!(sw.elevation(-33.5, -58.5), Some(0.0));
    assert_eq!(sw.elevation(-34.5, -58.5), None);

    // 1″ tiles: 3601²
    let one = vec![0u8; 2 * 3601 * 3601];
    let d1 = Dem::from_bytes("N00E000.hgt", &one).unwrap();
    assert!(close(d1.resolution_m(0.5), 30.7, 0.2));
}

#[test]
fn bad_dem_files_say_what_is_wrong() {
    let n = 1201usize;
    let err = Dem::from_bytes("N45E006.hgt", &vec![0u8; 2 * n * n - 2])
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("N45E006.hgt: 2884800 bytes is not an SRTM tile"),
        "{err}"
    );
    let err = Dem::from_bytes("dem.hgt", &vec![0u8; 2 * n * n])
        .unwrap_err()
        .to_string();
    assert!(err.contains("dem.hgt") && err.contains("N45E006"), "{err}");
    let err = Dem::from_bytes("dem.png", b"x").unwrap_err().to_string();
    assert!(err.starts_with("dem.png: not a DEM"), "{err}");

    let good = tiff_bytes!(
        colortype::Gray32Float,
        2,
        2,
        [1.0f32, 2.0, 3.0, 4.0],
        geographic(),
        [0.001, 0.001, 0.0],
        [0.0, 0.0, 0.0, 6.0, 46.0, 0.0],
        None
    );
    assert!(Dem::from_bytes("ok.tif", &good).is_ok());
    // truncated: the header survives, the directory and data do not
    let err = Dem::from_bytes("cut.tif", &good[..good.len() / 3])
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("cut.tif: corrupt or truncated GeoTIFF"),
        "{err}"
    );
    let err = Dem::from_bytes("junk.tif", b"II*\0garbage")
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("junk.tif: corrupt or truncated GeoTIFF"),
        "{err}"
    );

    // Web Mercator is refused by its code
    let merc = tiff_bytes!(
        colortype::Gray32Float,
        2,
        2,
        [1.0f32, 2.0, 3.0, 4.0],
        projected(3857, 1),
        [10.0, 10.0, 0.0],
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        None
    );
    let err = Dem::from_bytes("merc.tif", &merc).unwrap_err().to_string();
    assert!(
        err.starts_with("merc.tif: unsupported CRS EPSG:3857"),
        "{err}"
    );
    // a geographic CRS on another datum (ETRS89)
    let etrs = tiff_bytes!(
        colortype::Gray32Float,
        2,
        2,
        [1.0f32, 2.0, 3.0, 4.0],
        keys(&[(1024, 2), (2048, 4258)]),
        [0.001, 0.001, 0.0],
        [0.0, 0.0, 0.0, 6.0, 46.0, 0.0],
        None
    );
    let err = Dem::from_bytes("etrs.tif", &etrs).unwrap_err().to_string();
    assert!(err.contains("EPSG:4258"), "{err}");

    // an RGB picture is not a DEM
    let mut buf = Cursor::new(Vec::new());
    TiffEncoder::new(&mut buf)
        .unwrap()
        .write_image::<colortype::RGB8>(2, 2, &[0u8; 12])
        .unwrap();
    let err = Dem::from_bytes("photo.tif", &buf.into_inner())
        .unwrap_err()
        .to_string();
    assert!(
        err.starts_with("photo.tif: is a") && err.contains("one band"),
        "{err}"
    );

    // a plain TIFF without GeoKeys
    let mut buf = Cursor::new(Vec::new());
    TiffEncoder::new(&mut buf)
        .unwrap()
        .write_image::<colortype::Gray32Float>(2, 2, &[0f32; 4])
        .unwrap();
    let err = Dem::from_bytes("plain.tif", &buf.into_inner())
        .unwrap_err()
        .to_string();
    assert!(err.contains("not a GeoTIFF"), "{err}");
}
