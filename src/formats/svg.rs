//! SVG pictures of a plan: the route map and the convergence curve. Pure:
//! values in, a `String` out.
//!
//! Both are deterministic: coordinates are printed with two decimals, items
//! in the order of the problem and plan, so the same plan gives the same bytes.
//! North is up on the map; one pixel is the same number of metres both ways.

use crate::plan::{Leg, Plan};
use crate::scenario::model::{Problem, Pt, Shape};
use std::fmt::Write as _;

/// Width of the map area, pixels (the legend sits to its right).
const MAP_PX: f64 = 760.0;
const PAD: f64 = 20.0;
const LEGEND_W: f64 = 230.0;
const TITLE_H: f64 = 36.0;
const FOOT_H: f64 = 50.0;

/// A number with two decimals, never `-0.00`.
fn f2(v: f64) -> String {
    let s = format!("{v:.2}");
    if s == "-0.00" {
        "0.00".to_string()
    } else {
        s
    }
}

/// XML text / attribute escape.
fn esc(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if (c as u32) < 0x20 && c != '\t' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// World (ENU metres) to picture (pixels) mapping.
struct View {
    x0: f64,
    y1: f64,
    scale: f64,
    left: f64,
    top: f64,
}

impl View {
    fn x(&self, x: f64) -> f64 {
        self.left + (x - self.x0) * self.scale
    }
    fn y(&self, y: f64) -> f64 {
        self.top + (self.y1 - y) * self.scale
    }
    fn pt(&self, p: Pt) -> String {
        format!("{},{}", f2(self.x(p.x)), f2(self.y(p.y)))
    }
    fn points(&self, ps: &[Pt]) -> String {
        ps.iter().map(|&p| self.pt(p)).collect::<Vec<_>>().join(" ")
    }
}

/// The bounding box of finite points, or a unit box at 0 when there are none.
fn bounds<'a>(pts: impl Iterator<Item = &'a Pt>) -> (f64, f64, f64, f64) {
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for p in pts.filter(|p| p.x.is_finite() && p.y.is_finite()) {
        x0 = x0.min(p.x);
        y0 = y0.min(p.y);
        x1 = x1.max(p.x);
        y1 = y1.max(p.y);
    }
    if x0 > x1 {
        return (0.0, 0.0, 1.0, 1.0);
    }
    (x0, y0, x1, y1)
}

/// 1, 2 or 5 times a power of ten, at most `limit` (for a scale bar).
fn nice_floor(limit: f64) -> f64 {
    if !(limit.is_finite() && limit > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(limit.log10().floor());
    [5.0, 2.0, 1.0]
        .iter()
        .map(|m| m * p)
        .find(|&v| v <= limit)
        .unwrap_or(p)
}

/// 1, 2 or 5 times a power of ten, at least `x` (for tick steps).
fn nice_ceil(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * p)
        .find(|&v| v >= x * (1.0 - 1e-12))
        .unwrap_or(10.0 * p)
}

/// A tick label: as few decimals as the step needs.
fn tick_label(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 {
        0
    } else {
        (-step.log10().floor()) as usize
    };
    let s = format!("{v:.decimals$}");
    if s.starts_with('-') && s.trim_start_matches(['-', '0', '.']).is_empty() {
        s.trim_start_matches('-').to_string()
    } else {
        s
    }
}

fn leg_is_detour(leg: &Leg) -> bool {
    leg.detoured && leg.path.len() >= 2
}

/// Colours of the sorties on the map, in turn.
const SORTIE_COLOURS: [&str; 8] = [
    "#1f5fbf", "#c2185b", "#2e7d32", "#6a1b9a", "#00838f", "#ad5700", "#455a64", "#9e9d24",
];

fn sortie_colour(k: usize) -> &'static str {
    SORTIE_COLOURS[k % SORTIE_COLOURS.len()]
}

/// A duration as the CLI prints it: `XmYYs`, or `HhMMmSSs` from an hour.
fn hms(s: f64) -> String {
    let t = if s.is_finite() {
        s.round().max(0.0)
    } else {
        0.0
    } as u64;
    if t >= 3600 {
        format!("{}h{:02}m{:02}s", t / 3600, t / 60 % 60, t % 60)
    } else {
        format!("{}m{:02}s", t / 60, t % 60)
    }
}

/// One legend entry: the class of the map elements it explains, a glyph
/// (SVG drawn in a 22 × 12 box at the origin) and its text.
struct Entry {
    class: String,
    glyph: String,
    text: String,
}

/// A map picture built in layers. Each layer draws into its own group and
/// adds a legend entry for a class only when it draws an element of it, so
/// the legend lists exactly what is on the map. North is up; one pixel is
/// the same number of metres both ways.
///
/// The layers of the route and area pictures are the functions below
/// (`field_layer`, `obstacle_layer`, `spot_work_layer`, `route_layer`,
/// `area_work_layer`, `home_layer`); another picture (an application map,
/// say) draws its own layer with [`Canvas::layer`], [`Canvas::element`] and
/// [`Canvas::legend`] between them.
pub struct Canvas {
    view: View,
    span: f64,
    map_w: f64,
    map_h: f64,
    defs: Vec<&'static str>,
    body: String,
    legend: Vec<Entry>,
}

impl Canvas {
    /// A canvas whose map shows the field, home, the spray points, the
    /// obstacles with their margins and `extra` points.
    pub fn new(problem: &Problem, plan: &Plan, extra: &[Pt]) -> Canvas {
        let mut all: Vec<Pt> = problem.field.clone();
        all.push(problem.home);
        all.extend(problem.spray_points.iter().map(|s| s.at));
        all.extend(extra.iter().copied());
        extend_with_obstacles(&mut all, problem, plan);
        let (x0, y0, x1, y1) = bounds(all.iter());
        let span = (x1 - x0).max(y1 - y0).max(1e-6);
        let scale = MAP_PX / span;
        Canvas {
            view: View {
                x0,
                y1,
                scale,
                left: PAD,
                top: TITLE_H + PAD,
            },
            span,
            map_w: (x1 - x0) * scale,
            map_h: ((y1 - y0) * scale).max(200.0),
            defs: Vec::new(),
            body: String::new(),
            legend: Vec::new(),
        }
    }

    /// A `<pattern>` or `<marker>` the layer's elements refer to, kept once.
    pub fn def(&mut self, def: &'static str) {
        if !self.defs.contains(&def) {
            self.defs.push(def);
        }
    }

    /// Opens a layer's group; every element up to the next `layer` (or the
    /// end) is in it.
    pub fn layer(&mut self, name: &str) {
        if !self.body.is_empty() {
            self.body.push_str("</g>\n");
        }
        let _ = writeln!(self.body, r#"<g class="layer-{}">"#, esc(name));
    }

    /// One SVG element, as written.
    pub fn element(&mut self, svg: &str) {
        self.body.push_str(svg);
        self.body.push('\n');
    }

    /// A legend entry for the elements of `class` (a class token they
    /// carry), once per class, in the order first drawn. Call it when an
    /// element of the class is drawn.
    pub fn legend(&mut self, class: &str, glyph: &str, text: &str) {
        if !self.legend.iter().any(|e| e.class == class) {
            self.legend.push(Entry {
                class: class.to_string(),
                glyph: glyph.to_string(),
                text: text.to_string(),
            });
        }
    }

    /// `x,y` pixels of a point.
    pub fn pt(&self, p: Pt) -> String {
        self.view.pt(p)
    }

    /// `x,y x,y ...` pixels of a polyline.
    pub fn points(&self, ps: &[Pt]) -> String {
        self.view.points(ps)
    }

    /// Pixels per metre.
    pub fn scale(&self) -> f64 {
        self.view.scale
    }

    /// The whole picture: title, the layers, a scale bar, the legend with
    /// `lines` of figures under it, and a north arrow.
    pub fn finish(mut self, title: &str, lines: &[String]) -> String {
        if !self.body.is_empty() {
            self.body.push_str("</g>\n");
        }
        // the legend's width from its longest text (12 px sans-serif), its
        // height from its entries and lines
        let longest = self
            .legend
            .iter()
            .map(|e| e.text.chars().count() + 5)
            .chain(lines.iter().map(|l| l.chars().count()))
            .max()
            .unwrap_or(0);
        let legend_w = LEGEND_W.max(6.8 * longest as f64 + 20.0);
        let legend_h =
            10.0 + 24.0 * self.legend.len() as f64 + 10.0 + 18.0 * lines.len() as f64 + 30.0;
        let width = PAD + self.map_w.max(200.0) + PAD + legend_w;
        let height =
            (TITLE_H + PAD + self.map_h.max(300.0) + FOOT_H).max(TITLE_H + PAD + legend_h + PAD);
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif">"#,
            w = f2(width),
            h = f2(height)
        );
        s.push_str("<defs>\n");
        for d in &self.defs {
            s.push_str(d);
            s.push('\n');
        }
        s.push_str("</defs>\n");
        let _ = writeln!(
            s,
            r##"<rect x="0" y="0" width="{}" height="{}" fill="#ffffff"/>"##,
            f2(width),
            f2(height)
        );
        let _ = writeln!(
            s,
            r##"<text x="{}" y="24" font-size="18" font-weight="bold" fill="#222222">{}</text>"##,
            f2(PAD),
            esc(title)
        );
        s.push_str(&self.body);

        // Scale bar (bottom left).
        let bar_m = nice_floor(self.span / 5.0);
        let bar_px = bar_m * self.view.scale;
        let by = TITLE_H + PAD + self.map_h.max(300.0) + 25.0;
        let _ = writeln!(
            s,
            r##"<g class="scalebar"><rect x="{}" y="{}" width="{}" height="6" fill="#222222"/><rect x="{}" y="{}" width="{}" height="6" fill="#ffffff" stroke="#222222" stroke-width="1"/><text x="{}" y="{}" font-size="12" fill="#222222">{} m</text></g>"##,
            f2(PAD),
            f2(by),
            f2(bar_px / 2.0),
            f2(PAD + bar_px / 2.0),
            f2(by),
            f2(bar_px / 2.0),
            f2(PAD + bar_px + 8.0),
            f2(by + 7.0),
            tick_label(bar_m, bar_m)
        );

        // Legend: what the layers drew, then the figures.
        let lx = PAD + self.map_w.max(200.0) + PAD;
        let mut ly = TITLE_H + PAD + 10.0;
        let _ = writeln!(s, r##"<g class="legend" font-size="12" fill="#222222">"##);
        for e in &self.legend {
            let _ = writeln!(
                s,
                r#"<g class="legend-entry" data-for="{}" transform="translate({},{})">{}<text x="30" y="0">{}</text></g>"#,
                esc(&e.class),
                f2(lx),
                f2(ly),
                e.glyph,
                esc(&e.text)
            );
            ly += 24.0;
        }
        ly += 10.0;
        for line in lines {
            let _ = writeln!(
                s,
                r#"<text x="{}" y="{}">{}</text>"#,
                f2(lx),
                f2(ly),
                esc(line)
            );
            ly += 18.0;
        }
        s.push_str("</g>\n");
        // North arrow (under the legend, off the map).
        let nx = lx + 11.0;
        let ny = ly + 4.0;
        let _ = writeln!(
            s,
            r##"<g class="north"><path d="M{},{} l-7,18 l7,-5 l7,5 z" fill="#222222"/><text x="{}" y="{}" font-size="12" text-anchor="middle" fill="#222222">N</text></g>"##,
            f2(nx),
            f2(ny + 12.0),
            f2(nx),
            f2(ny + 8.0)
        );
        s.push_str("</svg>\n");
        s
    }
}

/// Adds the grown and the real obstacles' extents to the map's points.
fn extend_with_obstacles(all: &mut Vec<Pt>, problem: &Problem, plan: &Plan) {
    for g in &plan.grown {
        all.extend(g.ring.iter().copied());
    }
    for o in &problem.obstacles {
        match &o.shape {
            Shape::Polygon(r) => all.extend(r.iter().copied()),
            Shape::Circle { center, radius } => {
                all.push(Pt {
                    x: center.x - radius,
                    y: center.y - radius,
                });
                all.push(Pt {
                    x: center.x + radius,
                    y: center.y + radius,
                });
            }
        }
    }
}

const HATCH: &str = r##"<pattern id="hatch" width="6" height="6" patternUnits="userSpaceOnUse" patternTransform="rotate(45)"><rect width="6" height="6" fill="#f3ead7"/><line x1="0" y1="0" x2="0" y2="6" stroke="#b9a67a" stroke-width="2"/></pattern>"##;
const NOSPRAY: &str = r##"<pattern id="nospray" width="8" height="8" patternUnits="userSpaceOnUse" patternTransform="rotate(-45)"><rect width="8" height="8" fill="#dcebf7"/><line x1="0" y1="0" x2="0" y2="8" stroke="#2b6ca3" stroke-width="2"/></pattern>"##;
const ARROW: &str = r##"<marker id="arrow" viewBox="0 0 10 10" refX="5" refY="5" markerWidth="5" markerHeight="5" orient="auto"><path d="M0,0 L10,5 L0,10 z" fill="#1f5fbf"/></marker>"##;

/// The field.
fn field_layer(c: &mut Canvas, problem: &Problem) {
    c.layer("field");
    let el = format!(
        r##"<polygon class="field" points="{}" fill="#e9f4e1" stroke="#3f7d2c" stroke-width="2"/>"##,
        c.points(&problem.field)
    );
    c.element(&el);
    c.legend(
        "field",
        r##"<rect x="0" y="-9" width="22" height="12" fill="#e9f4e1" stroke="#3f7d2c" stroke-width="2"/>"##,
        "field",
    );
}

/// No-spray zones hatched, obstacles (blocking filled, low ones hatched:
/// overflown, never sprayed) and the blocking ones' grown margins dashed.
fn obstacle_layer(c: &mut Canvas, problem: &Problem, plan: &Plan) {
    c.layer("obstacles");
    if let Some(a) = &problem.area {
        for z in &a.no_spray {
            c.def(NOSPRAY);
            let el = format!(
                r##"<polygon class="nospray" points="{}" fill="url(#nospray)" stroke="#2b6ca3" stroke-width="1.5"><title>{} (no spray)</title></polygon>"##,
                c.points(&z.ring),
                esc(&z.id)
            );
            c.element(&el);
            c.legend(
                "nospray",
                r##"<rect x="0" y="-9" width="22" height="12" fill="url(#nospray)" stroke="#2b6ca3"/>"##,
                "no-spray zone",
            );
        }
    }
    for o in &problem.obstacles {
        let overflown = plan.overflown.iter().any(|id| id == &o.id);
        let (class, fill, stroke) = if overflown {
            c.def(HATCH);
            c.legend(
                "overflown",
                r##"<rect x="0" y="-9" width="22" height="12" fill="url(#hatch)" stroke="#b9a67a"/>"##,
                if problem.area.is_some() {
                    "low obstacle: overflown, not sprayed"
                } else {
                    "overflown obstacle (low)"
                },
            );
            ("obstacle overflown", "url(#hatch)", "#b9a67a")
        } else {
            c.legend(
                "blocking",
                r##"<rect x="0" y="-9" width="22" height="12" fill="#9b3b2f"/>"##,
                "blocking obstacle",
            );
            ("obstacle blocking", "#9b3b2f", "#5e1f17")
        };
        let title = format!(
            "<title>{} ({} m{})</title>",
            esc(&o.id),
            f2(o.height),
            if overflown { ", overflown" } else { "" }
        );
        let el = match &o.shape {
            Shape::Polygon(r) => format!(
                r#"<polygon class="{class}" points="{}" fill="{fill}" stroke="{stroke}" stroke-width="1">{title}</polygon>"#,
                c.points(r)
            ),
            Shape::Circle { center, radius } => format!(
                r#"<circle class="{class}" cx="{}" cy="{}" r="{}" fill="{fill}" stroke="{stroke}" stroke-width="1">{title}</circle>"#,
                f2(c.view.x(center.x)),
                f2(c.view.y(center.y)),
                f2((radius * c.scale()).max(2.0))
            ),
        };
        c.element(&el);
    }
    for g in &plan.grown {
        let el = format!(
            r##"<polygon class="margin" points="{}" fill="none" stroke="#d2691e" stroke-width="1.2" stroke-dasharray="5,3"><title>{} + margin</title></polygon>"##,
            c.points(&g.ring),
            esc(&g.id)
        );
        c.element(&el);
        c.legend(
            "margin",
            r##"<rect x="0" y="-9" width="22" height="12" fill="none" stroke="#d2691e" stroke-dasharray="5,3"/>"##,
            "safety margin",
        );
    }
}

/// The spot route: one line (or one per sortie, each in its colour), the
/// detour legs over it, and an arrow at the middle of each straight leg.
fn route_layer(c: &mut Canvas, plan: &Plan, sorties: &[Vec<Pt>]) {
    c.layer("transits");
    let route = plan.route();
    if sorties.is_empty() && route.len() >= 2 {
        let el = format!(
            r##"<polyline class="route" points="{}" fill="none" stroke="#1f5fbf" stroke-width="2" stroke-linejoin="round"/>"##,
            c.points(&route)
        );
        c.element(&el);
        c.legend(
            "route",
            r##"<line x1="0" y1="-3" x2="22" y2="-3" stroke="#1f5fbf" stroke-width="2"/>"##,
            "route",
        );
    }
    for (k, r) in sorties.iter().enumerate() {
        let colour = sortie_colour(k);
        let el = format!(
            r##"<polyline class="route sortie s{}" points="{}" fill="none" stroke="{colour}" stroke-width="2" stroke-linejoin="round"><title>sortie {}</title></polyline>"##,
            k + 1,
            c.points(r),
            k + 1
        );
        c.element(&el);
        c.legend(
            &format!("s{}", k + 1),
            &format!(
                r##"<line x1="0" y1="-3" x2="22" y2="-3" stroke="{colour}" stroke-width="2"/>"##
            ),
            &format!("sortie {}", k + 1),
        );
    }
    for leg in plan.legs.iter().filter(|l| leg_is_detour(l)) {
        let el = format!(
            r##"<polyline class="detour" points="{}" fill="none" stroke="#ff8c00" stroke-width="3.5" stroke-linejoin="round"/>"##,
            c.points(&leg.path)
        );
        c.element(&el);
        c.legend(
            "detour",
            r##"<line x1="0" y1="-3" x2="22" y2="-3" stroke="#ff8c00" stroke-width="3.5"/>"##,
            "detour leg",
        );
    }
    let marker_r = 8.0;
    for leg in &plan.legs {
        if let (Some(a), Some(b)) = (leg.path.first(), leg.path.last()) {
            let len = (b.x - a.x).hypot(b.y - a.y);
            if leg.path.len() == 2 && len * c.scale() > 4.0 * marker_r {
                let m = Pt {
                    x: (a.x + b.x) / 2.0,
                    y: (a.y + b.y) / 2.0,
                };
                let e = Pt {
                    x: m.x + (b.x - a.x) / len * 0.5 / c.scale(),
                    y: m.y + (b.y - a.y) / len * 0.5 / c.scale(),
                };
                c.def(ARROW);
                let el = format!(
                    r#"<polyline class="arrow" points="{} {}" fill="none" stroke="none" marker-end="url(#arrow)"/>"#,
                    c.pt(m),
                    c.pt(e)
                );
                c.element(&el);
            }
        }
    }
}

/// The spray points, numbered in visiting order (blank when not visited).
fn spot_work_layer(c: &mut Canvas, problem: &Problem, plan: &Plan) {
    c.layer("work");
    let marker_r = 8.0;
    let mut visit: Vec<Option<usize>> = vec![None; problem.spray_points.len()];
    for (k, &i) in plan.order.iter().enumerate() {
        if let Some(v) = visit.get_mut(i) {
            *v = Some(k + 1);
        }
    }
    for (i, sp) in problem.spray_points.iter().enumerate() {
        let (cx, cy) = (c.view.x(sp.at.x), c.view.y(sp.at.y));
        let label = visit
            .get(i)
            .copied()
            .flatten()
            .map(|k| k.to_string())
            .unwrap_or_else(|| "?".to_string());
        let el = format!(
            r##"<circle class="spray" cx="{}" cy="{}" r="{}" fill="#ffffff" stroke="#1b7f3b" stroke-width="2"><title>{} (visit {}, hover {} s)</title></circle>"##,
            f2(cx),
            f2(cy),
            f2(marker_r),
            esc(&sp.id),
            label,
            f2(sp.hover_s)
        );
        c.element(&el);
        let el = format!(
            r##"<text class="visit" x="{}" y="{}" font-size="9" font-weight="bold" fill="#1b4f2b" text-anchor="middle">{}</text>"##,
            f2(cx),
            f2(cy + 3.2),
            label
        );
        c.element(&el);
        c.legend(
            "spray",
            r##"<circle cx="11" cy="-3" r="8" fill="#ffffff" stroke="#1b7f3b" stroke-width="2"/>"##,
            "spray point (visit number)",
        );
    }
}

/// Home, drawn last so that it stays on top.
fn home_layer(c: &mut Canvas, problem: &Problem) {
    c.layer("home");
    let (hx, hy) = (c.view.x(problem.home.x), c.view.y(problem.home.y));
    let el = format!(
        r##"<rect class="home" x="{}" y="{}" width="16" height="16" fill="#222222"><title>home</title></rect>"##,
        f2(hx - 8.0),
        f2(hy - 8.0)
    );
    c.element(&el);
    let el = format!(
        r##"<text x="{}" y="{}" font-size="11" font-weight="bold" fill="#ffffff" text-anchor="middle">H</text>"##,
        f2(hx),
        f2(hy + 4.0)
    );
    c.element(&el);
    c.legend(
        "home",
        r##"<rect x="3" y="-11" width="16" height="16" fill="#222222"/>"##,
        "home",
    );
}

/// The route map: field, obstacles (blocking filled, overflown hatched),
/// grown margins (dashed), the route with its detour legs highlighted, the
/// spray points numbered in visiting order, home, a scale bar, a north
/// arrow and a legend of what is drawn.
pub fn route_svg(problem: &Problem, plan: &Plan) -> String {
    spot_svg(problem, plan, &[])
}

/// [`route_svg`] of a job of several sorties: `plan` is the whole job,
/// `sorties` each sortie's route (home to home), drawn each in its own
/// colour with a legend entry.
pub fn sorties_svg(problem: &Problem, plan: &Plan, sorties: &[Vec<Pt>]) -> String {
    spot_svg(problem, plan, sorties)
}

fn spot_svg(problem: &Problem, plan: &Plan, sorties: &[Vec<Pt>]) -> String {
    let route = plan.route();
    let mut extra = route.clone();
    extra.extend(sorties.iter().flatten().copied());
    let mut c = Canvas::new(problem, plan, &extra);
    field_layer(&mut c, problem);
    obstacle_layer(&mut c, problem, plan);
    route_layer(&mut c, plan, sorties);
    spot_work_layer(&mut c, problem, plan);
    home_layer(&mut c, problem);
    let title = format!(
        "{} — route {} m, {} spray points",
        problem.name,
        f2(plan.length_m),
        problem.spray_points.len()
    );
    let detours = plan.legs.iter().filter(|l| leg_is_detour(l)).count();
    let lines = [
        format!("length {} m", f2(plan.length_m)),
        format!("{} legs, {} detoured", plan.legs.len(), detours),
        format!("F = {}", f2(plan.fitness.f)),
        format!(
            "altitude {} m, margin {} m",
            f2(problem.vehicle.altitude),
            f2(problem.planner.safety_margin)
        ),
    ];
    c.finish(&title, &lines)
}

/// What a stretch of a sortie's coverage is, as drawn.
#[derive(Clone, Copy, PartialEq)]
enum Flown {
    Ring,
    Swath,
    /// Pump off between two swaths of one boustrophedon cell.
    Turn,
    Transit,
}

fn flown_kind(stretches: &[crate::coverage::Stretch], i: usize) -> Flown {
    use crate::coverage::StretchKind as K;
    match stretches[i].kind {
        K::Headland { .. } => Flown::Ring,
        K::Swath { .. } => Flown::Swath,
        K::Transit => {
            let cell = |j: Option<usize>| match j.and_then(|j| stretches.get(j)).map(|s| s.kind) {
                Some(K::Swath { cell }) => Some(cell),
                _ => None,
            };
            match (cell(i.checked_sub(1)), cell(Some(i + 1))) {
                (Some(a), Some(b)) if a == b => Flown::Turn,
                _ => Flown::Transit,
            }
        }
    }
}

/// The area's planned strips, the swath wide: headland rings and swaths.
fn strip_layer(c: &mut Canvas, cov: &crate::coverage::Coverage) {
    use crate::coverage::StretchKind as K;
    c.layer("strips");
    let width = f2((cov.swath_m * c.scale()).max(1.0));
    for st in &cov.stretches {
        let el = match st.kind {
            K::Headland { pass } => {
                c.legend(
                    "headland",
                    r##"<rect x="0" y="-9" width="22" height="12" fill="#7fbf3f" fill-opacity="0.55"/>"##,
                    "headland ring strip (swath wide)",
                );
                format!(
                    r##"<polyline class="headland" points="{}" fill="none" stroke="#7fbf3f" stroke-opacity="0.55" stroke-width="{width}" stroke-linejoin="round"><title>headland pass {}</title></polyline>"##,
                    c.points(&st.path),
                    pass + 1
                )
            }
            K::Swath { cell } => {
                c.legend(
                    "swath",
                    r##"<rect x="0" y="-9" width="22" height="12" fill="#3f9f5f" fill-opacity="0.3"/>"##,
                    "swath strip (swath wide)",
                );
                format!(
                    r##"<polyline class="swath" points="{}" fill="none" stroke="#3f9f5f" stroke-opacity="0.3" stroke-width="{width}"><title>swath {} (cell {})</title></polyline>"##,
                    c.points(&st.path),
                    st.swath.map_or(0, |k| k + 1),
                    cell + 1
                )
            }
            K::Transit => continue,
        };
        c.element(&el);
    }
}

/// What each sortie flies, in its colour: headland rings and swath lines
/// with the pump on (lead-in and lead-out included), the turns between
/// swaths, the transits (dashed), and a breakpoint where a sortie ends and
/// the next one starts.
fn area_work_layer(c: &mut Canvas, sorties: &[(usize, &crate::coverage::Coverage)]) {
    c.layer("work");
    let grey = "#555555";
    let style = |kind: Flown| match kind {
        Flown::Ring => ("ring-line", "2.4", "", "headland ring flown, pump on"),
        Flown::Swath => ("swath-line", "1.4", "", "swath flown, pump on"),
        Flown::Turn => ("turn", "0.8", "", "turn between swaths, pump off"),
        Flown::Transit => (
            "transit",
            "1.3",
            r#" stroke-dasharray="6,3""#,
            "transit, pump off",
        ),
    };
    // the kinds of line first (in this order), then the sorties' colours
    for kind in [Flown::Ring, Flown::Swath, Flown::Turn, Flown::Transit] {
        let drawn = sorties
            .iter()
            .any(|(_, p)| (0..p.stretches.len()).any(|i| flown_kind(&p.stretches, i) == kind));
        if drawn {
            let (class, width, dash, text) = style(kind);
            c.legend(
                class,
                &format!(
                    r##"<line x1="0" y1="-3" x2="22" y2="-3" stroke="{grey}" stroke-width="{width}"{dash}/>"##
                ),
                text,
            );
        }
    }
    let mut breakpoints = false;
    for (k, (index, part)) in sorties.iter().enumerate() {
        let colour = sortie_colour(k);
        let st = &part.stretches;
        let mut drew = false;
        for i in 0..st.len() {
            let (class, width, dash, _) = style(flown_kind(st, i));
            let pts = c.points(&st[i].flown());
            let el = format!(
                r##"<polyline class="{class} s{index}" points="{pts}" fill="none" stroke="{colour}" stroke-width="{width}" stroke-linejoin="round"{dash}><title>sortie {index}</title></polyline>"##
            );
            c.element(&el);
            drew = true;
        }
        if drew {
            c.legend(
                &format!("s{index}"),
                &format!(r##"<rect x="0" y="-9" width="22" height="12" fill="{colour}"/>"##),
                &format!("sortie {index}"),
            );
        }
        if k > 0 {
            if let Some(first) = st.iter().find(|t| t.spray) {
                let (x, y) = (c.view.x(first.path[0].x), c.view.y(first.path[0].y));
                let el = format!(
                    r##"<circle class="breakpoint" cx="{}" cy="{}" r="5" fill="#ffffff" stroke="{colour}" stroke-width="2.5"><title>breakpoint: sortie {index} starts {:.1} m along the coverage path</title></circle>"##,
                    f2(x),
                    f2(y),
                    first.start_m
                );
                c.element(&el);
                breakpoints = true;
            }
        }
    }
    if breakpoints {
        c.legend(
            "breakpoint",
            &format!(
                r##"<circle cx="11" cy="-3" r="5" fill="#ffffff" stroke="{grey}" stroke-width="2.5"/>"##
            ),
            "breakpoint: one sortie ends, the next starts",
        );
    }
}

/// The picture of an area job: the field, no-spray zones hatched, low
/// obstacles hatched, blocking obstacles with their margin, the planned
/// strips (headland rings, swaths), what each sortie flies in its colour
/// (`sorties`: index and its part of the coverage; empty: the whole
/// coverage as sortie 1) with a breakpoint where each one after the first
/// starts, the spray points of a mixed job, home, and a title with the
/// field, hectares, % covered, litres, sorties and `job_time_s`.
pub fn area_svg(
    problem: &Problem,
    plan: &Plan,
    cov: &crate::coverage::Coverage,
    sorties: &[(usize, &crate::coverage::Coverage)],
    job_time_s: f64,
) -> String {
    let whole = [(1, cov)];
    let parts: &[(usize, &crate::coverage::Coverage)] =
        if sorties.is_empty() { &whole } else { sorties };
    let extra: Vec<Pt> = parts
        .iter()
        .flat_map(|(_, p)| p.stretches.iter().flat_map(|s| s.flown()))
        .collect();
    let mut c = Canvas::new(problem, plan, &extra);
    field_layer(&mut c, problem);
    obstacle_layer(&mut c, problem, plan);
    strip_layer(&mut c, cov);
    area_work_layer(&mut c, parts);
    if !problem.spray_points.is_empty() {
        spot_work_layer(&mut c, problem, plan);
    }
    home_layer(&mut c, problem);
    let f = &cov.figures;
    let n = parts.len();
    let title = format!(
        "{} — {:.2} ha, {:.1} % covered, {:.1} L, {} sortie{}, job time {}",
        problem.name,
        f.sprayable_ha,
        f.covered_pct,
        f.litres,
        n,
        if n == 1 { "" } else { "s" },
        hms(job_time_s)
    );
    let lines = [
        format!(
            "swath {} m at bearing {:.1}°",
            f2(cov.swath_m),
            cov.bearing_deg
        ),
        format!("spraying speed {} m/s", f2(cov.spray_speed)),
        format!(
            "path {:.0} m, spraying {:.0} m, {} turns",
            f.path_m, f.spray_m, f.turns
        ),
        format!("altitude {} m", f2(problem.vehicle.altitude)),
    ];
    c.finish(&title, &lines)
}

/// Best fitness per iteration, with axes, ticks and labels (the paper's
/// Figs. 2 and 6). Non-finite values (and absurd ones beyond ±1e300, whose
/// range would overflow) are left out of the curve.
pub fn convergence_svg(convergence: &[f64], title: &str) -> String {
    let (w, h) = (640.0, 400.0);
    let (ml, mr, mt, mb) = (80.0, 24.0, 44.0, 56.0);
    let (pw, ph) = (w - ml - mr, h - mt - mb);
    let finite: Vec<(usize, f64)> = convergence
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, v)| v.is_finite() && v.abs() < 1e300)
        .collect();
    let (mut lo, mut hi) = finite
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &(_, v)| (a.min(v), b.max(v)));
    if finite.is_empty() {
        lo = 0.0;
        hi = 1.0;
    }
    if hi - lo < 1e-9 * hi.abs().max(1.0) {
        let pad = (hi.abs() * 0.01).max(1.0);
        lo -= pad;
        hi += pad;
    }
    let ystep = nice_ceil((hi - lo) / 5.0);
    let ylo = (lo / ystep).floor() * ystep;
    let yhi = (hi / ystep).ceil() * ystep;
    let n = convergence.len().max(2) - 1;
    let xstep = nice_ceil(n as f64 / 8.0).max(1.0);
    let px = |i: f64| ml + i / n as f64 * pw;
    let py = |v: f64| mt + (yhi - v) / (yhi - ylo) * ph;

    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif">"#
    );
    let _ = writeln!(
        s,
        r##"<rect x="0" y="0" width="{w}" height="{h}" fill="#ffffff"/>"##
    );
    let _ = writeln!(
        s,
        r##"<text x="{}" y="26" font-size="16" font-weight="bold" text-anchor="middle" fill="#222222">{}</text>"##,
        f2(w / 2.0),
        esc(title)
    );
    // Grid and ticks.
    let _ = writeln!(
        s,
        r##"<g class="yticks" font-size="11" fill="#222222" text-anchor="end">"##
    );
    let ny = ((yhi - ylo) / ystep).round() as usize;
    for k in 0..=ny.min(50) {
        let v = ylo + k as f64 * ystep;
        let y = py(v);
        let _ = writeln!(
            s,
            r##"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#e3e3e3"/><text x="{}" y="{}">{}</text>"##,
            f2(ml),
            f2(y),
            f2(ml + pw),
            f2(y),
            f2(ml - 6.0),
            f2(y + 4.0),
            tick_label(v, ystep)
        );
    }
    s.push_str("</g>\n");
    let _ = writeln!(
        s,
        r##"<g class="xticks" font-size="11" fill="#222222" text-anchor="middle">"##
    );
    let nx = (n as f64 / xstep).floor() as usize;
    for k in 0..=nx.min(50) {
        let i = k as f64 * xstep;
        let x = px(i);
        let _ = writeln!(
            s,
            r##"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#222222"/><text x="{}" y="{}">{}</text>"##,
            f2(x),
            f2(mt + ph),
            f2(x),
            f2(mt + ph + 5.0),
            f2(x),
            f2(mt + ph + 19.0),
            tick_label(i, xstep)
        );
    }
    s.push_str("</g>\n");
    // Axes.
    let _ = writeln!(
        s,
        r##"<polyline class="axes" points="{},{} {},{} {},{}" fill="none" stroke="#222222" stroke-width="1.2"/>"##,
        f2(ml),
        f2(mt),
        f2(ml),
        f2(mt + ph),
        f2(ml + pw),
        f2(mt + ph)
    );
    let _ = writeln!(
        s,
        r##"<text x="{}" y="{}" font-size="13" text-anchor="middle" fill="#222222">iteration</text>"##,
        f2(ml + pw / 2.0),
        f2(h - 14.0)
    );
    let _ = writeln!(
        s,
        r##"<text x="18" y="{}" font-size="13" text-anchor="middle" fill="#222222" transform="rotate(-90 18 {})">best fitness</text>"##,
        f2(mt + ph / 2.0),
        f2(mt + ph / 2.0)
    );
    // Curve.
    let pts: Vec<String> = finite
        .iter()
        .map(|&(i, v)| {
            let x = if convergence.len() == 1 {
                ml
            } else {
                px(i as f64)
            };
            format!("{},{}", f2(x), f2(py(v)))
        })
        .collect();
    let _ = writeln!(
        s,
        r##"<polyline class="curve" points="{}" fill="none" stroke="#1f5fbf" stroke-width="2"/>"##,
        pts.join(" ")
    );
    if let Some(&(_, last)) = finite.last() {
        let _ = writeln!(
            s,
            r##"<text x="{}" y="{}" font-size="11" text-anchor="end" fill="#1f5fbf">final {}</text>"##,
            f2(ml + pw),
            f2(mt - 6.0),
            f2(last)
        );
    } else {
        let _ = writeln!(
            s,
            r##"<text x="{}" y="{}" font-size="13" text-anchor="middle" fill="#888888">no data</text>"##,
            f2(ml + pw / 2.0),
            f2(mt + ph / 2.0)
        );
    }
    s.push_str("</svg>\n");
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{Fitness, GrownObstacle, Leg, Stop};
    use crate::scenario::{parse, Overrides, SourceKind};

    fn problem() -> Problem {
        parse(
            include_str!("../../missions/paper-30-obstacles.json"),
            SourceKind::Json,
            &Overrides::default(),
        )
        .unwrap()
    }

    /// A plan visiting the points in file order, with one made-up detour.
    fn plan(p: &Problem) -> Plan {
        let order: Vec<usize> = (0..p.spray_points.len()).collect();
        let mut stops = vec![Stop::Home];
        stops.extend(order.iter().map(|&i| Stop::Spray(i)));
        stops.push(Stop::Home);
        let at = |s: Stop| match s {
            Stop::Home => p.home,
            Stop::Spray(i) => p.spray_points[i].at,
        };
        let legs: Vec<Leg> = stops
            .windows(2)
            .enumerate()
            .map(|(k, w)| {
                let (a, b) = (at(w[0]), at(w[1]));
                let mut path = vec![a, b];
                if k == 3 {
                    path.insert(1, Pt { x: a.x, y: b.y });
                }
                let length_m = path
                    .windows(2)
                    .map(|s| (s[1].x - s[0].x).hypot(s[1].y - s[0].y))
                    .sum();
                Leg {
                    from: w[0],
                    to: w[1],
                    path,
                    length_m,
                    detoured: k == 3,
                }
            })
            .collect();
        let grown = p
            .obstacles
            .iter()
            .filter(|o| o.height > p.vehicle.altitude - 1.0)
            .map(|o| match &o.shape {
                Shape::Polygon(r) => GrownObstacle {
                    id: o.id.clone(),
                    ring: r
                        .iter()
                        .map(|q| Pt {
                            x: q.x + 1.0,
                            y: q.y + 1.0,
                        })
                        .collect(),
                    circle: None,
                    height: o.height,
                },
                Shape::Circle { center, radius } => GrownObstacle {
                    id: o.id.clone(),
                    ring: (0..16)
                        .map(|k| {
                            let a = k as f64 * std::f64::consts::TAU / 16.0;
                            Pt {
                                x: center.x + (radius + 2.0) * a.cos(),
                                y: center.y + (radius + 2.0) * a.sin(),
                            }
                        })
                        .collect(),
                    circle: Some((*center, radius + 2.0)),
                    height: o.height,
                },
            })
            .collect();
        Plan {
            length_m: legs.iter().map(|l| l.length_m).sum(),
            order,
            legs,
            fitness: Fitness {
                f_l: 1.0,
                f_c: 0.0,
                f_h: 0.0,
                f: 1.0,
            },
            convergence: vec![3.0, 2.0, 1.5],
            grown,
            overflown: vec!["tool-shed".into()],
        }
    }

    /// Tags balance: every `<x ...>` has its `</x>` (or is `<x .../>`), in order.
    fn well_formed(svg: &str) -> bool {
        let mut stack: Vec<String> = Vec::new();
        let mut rest = svg;
        while let Some(i) = rest.find('<') {
            rest = &rest[i + 1..];
            let Some(j) = rest.find('>') else {
                return false;
            };
            let tag = &rest[..j];
            rest = &rest[j + 1..];
            if let Some(name) = tag.strip_prefix('/') {
                if stack.pop().as_deref() != Some(name.trim()) {
                    return false;
                }
            } else if !tag.ends_with('/') {
                let name: String = tag.chars().take_while(|c| !c.is_whitespace()).collect();
                stack.push(name);
            }
            if tag.contains('<') {
                return false;
            }
        }
        stack.is_empty()
    }

    fn polyline_points(svg: &str, class: &str) -> Vec<usize> {
        let key = format!(r#"<polyline class="{class}" points=""#);
        svg.match_indices(&key)
            .map(|(i, _)| {
                let rest = &svg[i + key.len()..];
                let end = rest.find('"').unwrap_or(0);
                rest[..end].split_whitespace().count()
            })
            .collect()
    }

    #[test]
    fn route_map_is_well_formed_with_a_marker_per_spray_point_and_the_whole_route() {
        let p = problem();
        let pl = plan(&p);
        let svg = route_svg(&p, &pl);
        assert!(svg.starts_with("<svg "));
        assert!(well_formed(&svg), "unbalanced tags");
        assert_eq!(svg.matches(r#"<circle class="spray""#).count(), 30);
        assert_eq!(polyline_points(&svg, "route"), vec![pl.route().len()]);
        assert_eq!(
            polyline_points(&svg, "detour"),
            vec![3],
            "one detour leg drawn"
        );
        assert_eq!(svg.matches(r#"class="margin""#).count(), pl.grown.len());
        assert_eq!(svg.matches(r#"class="obstacle overflown""#).count(), 1);
        assert_eq!(svg.matches(r#"class="obstacle blocking""#).count(), 6);
        // visit numbers 1..=30 each appear once as marker labels
        for k in 1..=30 {
            assert!(
                svg.contains(&format!(r#"text-anchor="middle">{k}</text>"#)),
                "visit {k}"
            );
        }
        assert!(svg.contains(r#"class="scalebar""#) && svg.contains(" m</text>"));
    }

    #[test]
    fn route_map_puts_north_up() {
        let p = problem();
        let svg = route_svg(&p, &plan(&p));
        // P30 (656, 673) is north-east of home (10, 10): larger x, smaller y on screen.
        let find = |id: &str| {
            let i = svg.find(&format!("<title>{id} (visit")).unwrap();
            let head = &svg[..i];
            let c = head.rfind("<circle").unwrap();
            let tag = &head[c..];
            let num = |k: &str| -> f64 {
                let s = tag.find(k).unwrap() + k.len();
                tag[s..].split('"').next().unwrap().parse().unwrap()
            };
            (num("cx=\""), num("cy=\""))
        };
        let (x1, y1) = find("P29"); // (68.5, 94.5)
        let (x2, y2) = find("P30");
        assert!(x2 > x1 && y2 < y1);
    }

    #[test]
    fn route_map_is_deterministic_and_escapes_names() {
        let mut p = problem();
        p.name = "a <b> & \"c\"".into();
        let pl = plan(&p);
        let a = route_svg(&p, &pl);
        assert_eq!(a, route_svg(&p, &pl));
        assert!(a.contains("a &lt;b&gt; &amp; &quot;c&quot;"));
        assert!(well_formed(&a));
    }

    #[test]
    fn convergence_chart_has_a_point_per_iteration_axes_and_labels() {
        let conv: Vec<f64> = (0..201)
            .map(|i| 4000.0 - 1500.0 * (1.0 - (-(i as f64) / 30.0).exp()))
            .collect();
        let svg = convergence_svg(&conv, "paper-30: best fitness");
        assert!(well_formed(&svg));
        assert_eq!(polyline_points(&svg, "curve"), vec![201]);
        assert!(svg.contains(">iteration</text>") && svg.contains(">best fitness</text>"));
        assert!(svg.contains(">200</text>"), "last x tick");
        assert!(svg.matches("<line").count() >= 8, "ticks");
        assert_eq!(svg, convergence_svg(&conv, "paper-30: best fitness"));
    }

    #[test]
    fn convergence_chart_survives_empty_flat_and_non_finite_input() {
        for conv in [
            vec![],
            vec![5.0],
            vec![2.0, 2.0, 2.0],
            vec![f64::NAN, 1.0, f64::INFINITY, 0.5],
        ] {
            let svg = convergence_svg(&conv, "t");
            assert!(well_formed(&svg), "{conv:?}");
            assert!(!svg.contains("NaN") && !svg.contains("inf"), "{conv:?}");
            let finite = conv.iter().filter(|v| v.is_finite()).count();
            assert_eq!(polyline_points(&svg, "curve"), vec![finite]);
        }
    }

    #[test]
    fn nice_numbers_are_one_two_or_five_times_a_power_of_ten() {
        assert_eq!(nice_floor(140.0), 100.0);
        assert_eq!(nice_floor(260.0), 200.0);
        assert_eq!(nice_floor(0.7), 0.5);
        assert_eq!(nice_ceil(130.0), 200.0);
        assert_eq!(nice_ceil(0.03), 0.05);
        assert_eq!(tick_label(-0.0001, 0.5), "0.0");
    }

    proptest::proptest! {
        #[test]
        fn convergence_chart_is_well_formed_for_any_numbers(
            conv in proptest::collection::vec(proptest::num::f64::ANY, 0..300),
            title in ".{0,30}",
        ) {
            let svg = convergence_svg(&conv, &title);
            proptest::prop_assert!(well_formed(&svg));
            proptest::prop_assert!(!svg.contains("NaN") && !svg.contains("inf"));
        }
    }
}
