//! Writes the bundled hilly field's DEM, `missions/hilly-field.dem.tif`: a
//! WGS84 UTM zone 31 N (EPSG:32631) GeoTIFF, 32-bit float heights AMSL on a
//! 2 m grid (pixel-is-area), 480 m × 360 m around `missions/hilly-field.json`'s
//! field: about 26 m of gentle hills (slopes up to 17 %) and a knoll.
//!
//! `cargo run --release --example make_hilly_dem [OUT.tif]`

use std::f64::consts::PI;
use std::io::Cursor;
use tiff::encoder::{colortype, TiffEncoder};
use tiff::tags::Tag;

/// The scenario's origin (its ENU (0, 0)).
const ORIGIN: (f64, f64) = (51.9851, 5.6637);
const CELL_M: f64 = 2.0;
const WIDTH: usize = 240;
const HEIGHT: usize = 180;
/// The grid's north-west corner, metres east / north of the origin.
const WEST_M: f64 = -80.0;
const NORTH_M: f64 = 280.0;

/// Ground height at `(x, y)` metres east / north of the origin (UTM grid
/// metres; the field is small enough for them to agree within centimetres
/// of the ENU plane).
fn ground(x: f64, y: f64) -> f64 {
    10.0 + 9.0 * (2.0 * PI * x / 400.0).sin() * (2.0 * PI * y / 300.0).cos()
        + 8.0 * (-((x - 200.0).powi(2) + (y - 80.0).powi(2)) / 3600.0).exp()
        + 0.02 * x
}

fn main() {
    let out = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "missions/hilly-field.dem.tif".to_string());
    let (n0, e0, _) = utm::to_utm_wgs84(ORIGIN.0, ORIGIN.1, 31);
    // the corner of cell (0, 0) on whole metres
    let corner_e = (e0 + WEST_M).round();
    let corner_n = (n0 + NORTH_M).round();
    let mut z = Vec::with_capacity(WIDTH * HEIGHT);
    for r in 0..HEIGHT {
        for c in 0..WIDTH {
            let e = corner_e + (c as f64 + 0.5) * CELL_M;
            let n = corner_n - (r as f64 + 0.5) * CELL_M;
            let h = ground(e - e0, n - n0);
            z.push(((h * 100.0).round() / 100.0) as f32);
        }
    }
    let keys: [u16; 16] = [
        1, 1, 0, 3, // version 1.1.0, three keys
        1024, 0, 1, 1, // GTModelTypeGeoKey: projected
        1025, 0, 1, 1, // GTRasterTypeGeoKey: pixel-is-area
        3072, 0, 1, 32631, // ProjectedCSTypeGeoKey: WGS 84 / UTM zone 31N
    ];
    let mut buf = Cursor::new(Vec::new());
    {
        let mut enc = TiffEncoder::new(&mut buf).expect("tiff encoder");
        let mut img = enc
            .new_image::<colortype::Gray32Float>(WIDTH as u32, HEIGHT as u32)
            .expect("image");
        let e = img.encoder();
        e.write_tag(Tag::GeoKeyDirectoryTag, &keys[..])
            .expect("tag");
        e.write_tag(Tag::ModelPixelScaleTag, &[CELL_M, CELL_M, 0.0][..])
            .expect("tag");
        e.write_tag(
            Tag::ModelTiepointTag,
            &[0.0, 0.0, 0.0, corner_e, corner_n, 0.0][..],
        )
        .expect("tag");
        img.write_data(&z).expect("data");
    }
    let bytes = buf.into_inner();
    std::fs::write(&out, &bytes).expect("write the DEM");
    eprintln!(
        "wrote {out}: {} bytes, {WIDTH}×{HEIGHT} cells of {CELL_M} m",
        bytes.len()
    );
}
