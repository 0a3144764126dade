//! The application map as an SVG picture (`plan --dose-svg`): the field,
//! the no-spray zones and obstacles' sprayable holes, and every part of
//! the sprayable area coloured by its predicted dose over the planned rate
//! (not sprayed, under 0.9×, within ±10 %, 1.1-1.5×, above 1.5×), with the
//! shares in the legend. Text out, no I/O.

use crate::dose::{DoseFigures, DoseMap, OVER, WITHIN};
use crate::scenario::model::{Problem, Pt};
use std::fmt::Write as _;

/// Drawn cell side, in map cells (0.25 m each: 0.5 m blocks).
const STEP: usize = 2;
const PX: f64 = 760.0;
const PAD: f64 = 20.0;
const LEGEND_H: f64 = 80.0;

/// The dose classes: (fill, label).
const CLASSES: [(&str, &str); 6] = [
    ("#ffffff", "outside the sprayable area"),
    ("#d9d9d9", "not sprayed"),
    ("#9ecae1", "under 0.9×"),
    ("#31a354", "within ±10 %"),
    ("#fec44f", "1.1× to 1.5×"),
    ("#de2d26", "above 1.5×"),
];

/// XML text escape.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn class(map: &DoseMap, i: usize) -> usize {
    if !map.sprayable[i] {
        return if map.l_m2[i] > 0.0 { 5 } else { 0 };
    }
    if map.l_m2[i] <= 0.0 {
        return 1;
    }
    let r = map.ratio(i);
    if (r - 1.0).abs() <= WITHIN {
        3
    } else if r < 1.0 {
        2
    } else if r <= OVER {
        4
    } else {
        5
    }
}

/// The map of `map` over `problem`'s field.
pub fn dose_svg(problem: &Problem, map: &DoseMap, f: &DoseFigures) -> String {
    let w = map.nx as f64 * map.cell_m;
    let h = map.ny as f64 * map.cell_m;
    let scale = PX / w.max(h).max(1e-6);
    let (x0, y0) = (map.x0 - map.cell_m / 2.0, map.y0 - map.cell_m / 2.0);
    let sx = |x: f64| PAD + (x - x0) * scale;
    let sy = |y: f64| PAD + LEGEND_H + (y0 + h - y) * scale;
    let width = 2.0 * PAD + w * scale;
    let height = 2.0 * PAD + LEGEND_H + h * scale;
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{:.0}" height="{:.0}" viewBox="0 0 {:.0} {:.0}" font-family="sans-serif" font-size="12">"#,
        width, height, width, height
    );
    let _ = writeln!(
        s,
        r#"<text x="{PAD}" y="18" font-size="14">{}: predicted dose as flown</text><text x="{PAD}" y="62">{}</text>"#,
        esc(&problem.name),
        esc(&f.line())
    );
    for (k, (fill, label)) in CLASSES.iter().enumerate().skip(1) {
        let x = PAD + (k - 1) as f64 * 140.0;
        let _ = writeln!(
            s,
            r##"<rect x="{x:.0}" y="30" width="14" height="14" fill="{fill}" stroke="#555"/><text x="{:.0}" y="42">{label}</text>"##,
            x + 18.0
        );
    }
    let cell_px = map.cell_m * STEP as f64 * scale;
    s.push_str("<g class=\"dose\" shape-rendering=\"crispEdges\">\n");
    for iy in (0..map.ny).step_by(STEP) {
        let mut ix = 0;
        while ix < map.nx {
            let c = class(map, iy * map.nx + ix);
            let mut end = ix + STEP;
            while end < map.nx && class(map, iy * map.nx + end) == c {
                end += STEP;
            }
            if c != 0 {
                let x = sx(x0 + ix as f64 * map.cell_m);
                let y = sy(y0 + (iy + STEP) as f64 * map.cell_m);
                let _ = writeln!(
                    s,
                    r#"<rect x="{x:.2}" y="{y:.2}" width="{:.2}" height="{cell_px:.2}" fill="{}"/>"#,
                    (end.min(map.nx) - ix) as f64 * map.cell_m * scale,
                    CLASSES[c].0
                );
            }
            ix = end;
        }
    }
    s.push_str("</g>\n");
    let ring = |r: &[Pt]| {
        r.iter()
            .map(|p| format!("{:.2},{:.2}", sx(p.x), sy(p.y)))
            .collect::<Vec<_>>()
            .join(" ")
    };
    let _ = writeln!(
        s,
        r##"<polygon class="field" points="{}" fill="none" stroke="#333" stroke-width="1.5"/>"##,
        ring(&problem.field)
    );
    if let Some(a) = &problem.area {
        for z in &a.no_spray {
            let _ = writeln!(
                s,
                r##"<polygon class="nospray" points="{}" fill="none" stroke="#2b6ca3" stroke-width="1.5"><title>{} (no spray)</title></polygon>"##,
                ring(&z.ring),
                esc(&z.id)
            );
        }
    }
    s.push_str("</svg>\n");
    s
}
