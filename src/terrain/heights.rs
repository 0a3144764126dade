//! Heights above the ground of a mission file's rows over a DEM, and the
//! findings of its legs walked over it (`sprayplan show --dem`; pure).
//!
//! - Each row with a position gets the DEM's ground under it and its height
//!   above that ground: an AMSL row (frame 0 / 5) is its altitude less the
//!   ground; a row relative to home (3 / 6) is its altitude plus home's
//!   ground (the DEM under row 0) less the ground; a terrain-frame row
//!   (10 / 11) is above the ground already, as a vehicle following a
//!   rangefinder holds it; over an ArduPilot terrain database sent the DEM
//!   at `TERRAIN_SPACING` (`held`) it is above the ground the database
//!   holds, relative to home ([`super::grid::held_height`]), so its height
//!   above the DEM's ground is its altitude less the DEM's error there
//!   (the DEM less the held ground, less the same at home).
//! - The legs after take-off are walked as the firmware flies them: a
//!   straight line between the rows' heights (a terrain-frame row's height
//!   held above the ground along the leg), `NAV_LAND` level to its position
//!   then straight down. The pump's state comes from the file's own pump
//!   commands ([`PumpModel::infer`]).
//! - Findings: a leg that passes below the ground, or else, where the pump
//!   is on, a height further than the tolerance from the spray height (the
//!   take-off's height above the ground unless given). Each names the rows
//!   and the worst place.
//! - RTL is walked as ArduPilot flies it: from the last place straight home
//!   at max(the height there, `rtl_alt` above home's ground), a finding
//!   where that line comes lower over the ground than the spray height less
//!   the tolerance (below the ground without a spray height).

use super::{Dem, TerrainError};
use crate::geodesy::LocalFrame;
use crate::mission::check::is_nav;
use crate::mission::pump::{PumpEffect, PumpModel};
use crate::mission::{cmd, frame, MissionItem, MissionSet};
use crate::scenario::model::{Geodetic, Pt};

/// A row's place over the DEM.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RowHeight {
    /// The DEM's ground under the row, metres AMSL (None: outside the DEM
    /// or no data there).
    pub ground: Option<f64>,
    /// Its height above that ground.
    pub above: Option<f64>,
}

/// Every row's height above the ground and the findings of the walk.
#[derive(Clone, Debug, PartialEq)]
pub struct FileHeights {
    /// By row (index = seq); None for a row without a position.
    pub rows: Vec<Option<RowHeight>>,
    /// The ground under home (row 0).
    pub home_ground: f64,
    /// The spray height checked against, and where it came from.
    pub spray_height: Option<(f64, &'static str)>,
    pub tolerance: f64,
    /// One line each, naming the rows.
    pub findings: Vec<String>,
}

fn is_terrain(f: u8) -> bool {
    matches!(f, 10 | 11)
}

fn is_relative(f: u8) -> bool {
    matches!(
        f,
        frame::GLOBAL_RELATIVE_ALT | frame::GLOBAL_RELATIVE_ALT_INT
    )
}

fn is_amsl(f: u8) -> bool {
    matches!(f, frame::GLOBAL | frame::GLOBAL_INT)
}

/// A row with a place: a navigation item with a latitude/longitude in a
/// global frame.
fn has_place(it: &MissionItem) -> bool {
    is_nav(it.command)
        && (it.x != 0 || it.y != 0)
        && (is_terrain(it.frame) || is_relative(it.frame) || is_amsl(it.frame))
}

fn deg(it: &MissionItem) -> (f64, f64) {
    (f64::from(it.x) / 1e7, f64::from(it.y) / 1e7)
}

/// The heights of every row of `set` over `dem` and the walk's findings;
/// `spray_height` (metres above the ground) overrides the take-off's;
/// `rtl_alt` is the vehicle's `RTL_ALT` above home, metres. Refused when
/// the DEM has no ground under home (row 0): no height relative to home can
/// be placed.
pub fn file_heights(
    set: &MissionSet,
    dem: &Dem,
    spray_height: Option<f64>,
    tolerance: f64,
    rtl_alt: f64,
    held: Option<u16>,
) -> Result<FileHeights, TerrainError> {
    let items = &set.mission;
    let home = items.first().ok_or_else(|| TerrainError::Unsupported {
        file: dem.name().to_string(),
        reason: "the mission has no row 0 (home) to place its heights".to_string(),
    })?;
    let (hlat, hlon) = deg(home);
    let home_ground = match dem.elevation(hlat, hlon) {
        Some(g) => g,
        None => {
            let what = format!("home (row 0, {hlat:.7}, {hlon:.7})");
            return Err(match dem.outside_by_m(hlat, hlon) {
                Some(by_m) => TerrainError::NotCovered {
                    file: dem.name().to_string(),
                    what,
                    by_m,
                },
                None => TerrainError::NoData {
                    file: dem.name().to_string(),
                    what,
                },
            });
        }
    };
    // over a terrain database: the DEM less the ground it holds at a place
    let error_at = |lat: f64, lon: f64| -> f64 {
        held.and_then(|sp| {
            let g = dem.elevation(lat, lon)?;
            let h = super::grid::held_height(&|a, b| dem.elevation(a, b), lat, lon, sp)?;
            Some(g - h)
        })
        .unwrap_or(0.0)
    };
    let home_error = error_at(hlat, hlon);
    let residual = |lat: f64, lon: f64| error_at(lat, lon) - home_error;
    let above_of = |it: &MissionItem, ground: f64| -> f64 {
        let z = f64::from(it.z);
        if is_terrain(it.frame) {
            let (lat, lon) = deg(it);
            z - if has_place(it) {
                residual(lat, lon)
            } else {
                0.0
            }
        } else if is_relative(it.frame) {
            z + home_ground - ground
        } else {
            z - ground
        }
    };
    let mut rows = Vec::with_capacity(items.len());
    let mut findings = Vec::new();
    for (i, it) in items.iter().enumerate() {
        if i == 0 {
            rows.push(Some(RowHeight {
                ground: Some(home_ground),
                above: Some(if is_relative(it.frame) || is_terrain(it.frame) {
                    0.0
                } else {
                    f64::from(it.z) - home_ground
                }),
            }));
            continue;
        }
        if !has_place(it) {
            rows.push(None);
            continue;
        }
        let (lat, lon) = deg(it);
        let ground = dem.elevation(lat, lon);
        if ground.is_none() {
            findings.push(format!(
                "row {i} ({lat:.7}, {lon:.7}) is {}: its height above the ground is unknown",
                match dem.outside_by_m(lat, lon) {
                    Some(by) => format!("{by:.1} m outside the DEM"),
                    None => "over the DEM's nodata".to_string(),
                }
            ));
        }
        rows.push(Some(RowHeight {
            ground,
            above: ground.map(|g| above_of(it, g)),
        }));
    }
    let takeoff = items
        .iter()
        .enumerate()
        .find(|(_, it)| it.command == cmd::NAV_TAKEOFF);
    let spray = match (spray_height, takeoff) {
        (Some(h), _) => Some((h, "given")),
        (None, Some((k, _))) => rows
            .get(k)
            .copied()
            .flatten()
            .and_then(|r| r.above)
            .or_else(|| {
                // a take-off without a position climbs at home
                let it = &items[k];
                Some(above_of(it, home_ground))
            })
            .map(|h| (h, "the take-off's")),
        (None, None) => None,
    };

    // the walk, after take-off
    let origin = Geodetic {
        lat: hlat,
        lon: hlon,
        alt: home_ground,
    };
    let local = LocalFrame::new(origin);
    let step = (dem.resolution_m(hlat) / 4.0).clamp(0.25, 2.0);
    let pump = PumpModel::infer(items);
    let mut on = false;
    // the previous place: (row, position, height above its ground, AMSL)
    let mut prev: Option<(usize, Pt, f64, f64)> = None;
    let start = takeoff.map_or(1, |(k, _)| k);
    for (i, it) in items.iter().enumerate().skip(start) {
        match pump.effect(it) {
            PumpEffect::On => on = true,
            PumpEffect::Off => on = false,
            _ => {}
        }
        if it.command == cmd::NAV_RETURN_TO_LAUNCH {
            if let Some((pi, q, _, amsl_q)) = prev {
                let z = amsl_q.max(home_ground + rtl_alt);
                findings.extend(walk_rtl(
                    (pi, i),
                    q,
                    z,
                    rtl_alt,
                    dem,
                    &local,
                    step,
                    spray,
                    tolerance,
                ));
            }
            break;
        }
        let here = if it.command == cmd::NAV_TAKEOFF && !has_place(it) {
            Some((Pt { x: 0.0, y: 0.0 }, home_ground))
        } else if has_place(it) {
            let (lat, lon) = deg(it);
            dem.elevation(lat, lon)
                .map(|g| (local.latlon_to_pt(lat, lon), g))
        } else {
            None
        };
        let Some((p, g)) = here else {
            if has_place(it) {
                prev = None; // off the DEM: already a finding
            }
            continue;
        };
        let above = above_of(it, g);
        let amsl = g + above;
        if let Some((pi, q, above_q, amsl_q)) = prev {
            let landing = it.command == cmd::NAV_LAND;
            let leg = Leg {
                from_row: pi,
                to_row: i,
                a: q,
                b: p,
                above_a: above_q,
                above_b: above,
                amsl_a: amsl_q,
                amsl_b: if landing { amsl_q } else { amsl },
                terrain: is_terrain(it.frame) && !landing,
                spraying: on,
            };
            findings.extend(walk_leg(
                &leg, dem, &local, step, spray, tolerance, &residual,
            ));
        }
        prev = Some((i, p, above, amsl));
    }
    Ok(FileHeights {
        rows,
        home_ground,
        spray_height: spray,
        tolerance,
        findings,
    })
}

struct Leg {
    from_row: usize,
    to_row: usize,
    a: Pt,
    b: Pt,
    above_a: f64,
    above_b: f64,
    amsl_a: f64,
    amsl_b: f64,
    /// The vehicle holds the height above the ground along the leg.
    terrain: bool,
    spraying: bool,
}

/// RTL from row `rows.0` (the RTL is row `rows.1`) at `q`: straight home
/// (the local origin) level at `z` AMSL; a finding where it comes lowest,
/// when that is under the spray height less the tolerance (or below the
/// ground without a spray height).
#[allow(clippy::too_many_arguments)]
fn walk_rtl(
    rows: (usize, usize),
    q: Pt,
    z: f64,
    rtl_alt: f64,
    dem: &Dem,
    local: &LocalFrame,
    step: f64,
    spray: Option<(f64, &'static str)>,
    tol: f64,
) -> Option<String> {
    let len = q.x.hypot(q.y);
    let n = ((len / step).ceil() as usize).max(1);
    let mut lowest: Option<(f64, Pt)> = None;
    for k in 0..=n {
        let t = k as f64 / n as f64;
        let w = Pt {
            x: q.x * (1.0 - t),
            y: q.y * (1.0 - t),
        };
        let (lat, lon) = local.pt_to_latlon(w);
        let Some(g) = dem.elevation(lat, lon) else {
            continue;
        };
        if lowest.is_none_or(|(h, _)| z - g < h) {
            lowest = Some((z - g, w));
        }
    }
    let (above, w) = lowest?;
    let floor = spray.map_or(0.0, |(h, _)| h - tol);
    if above >= floor - 1e-6 {
        return None;
    }
    let (lat, lon) = local.pt_to_latlon(w);
    let what = match spray {
        Some((h, from)) if above >= 0.0 => format!(
            "{above:.1} m above the ground at ({lat:.7}, {lon:.7}), under the spray height {h:.1} m \
             less the tolerance {tol:.1} m ({from})"
        ),
        _ => format!("{:.1} m below the ground at ({lat:.7}, {lon:.7})", -above),
    };
    Some(format!(
        "the RTL at row {} from row {} (straight home at {z:.1} m AMSL: max(the height there, \
         RTL_ALT {rtl_alt:.0} m above home)): {what}",
        rows.1, rows.0
    ))
}

/// The findings of one leg: below the ground, and out of the spray band
/// with the pump on; the worst place of each.
fn walk_leg(
    leg: &Leg,
    dem: &Dem,
    local: &LocalFrame,
    step: f64,
    spray: Option<(f64, &'static str)>,
    tol: f64,
    residual: &dyn Fn(f64, f64) -> f64,
) -> Vec<String> {
    let len = (leg.b.x - leg.a.x).hypot(leg.b.y - leg.a.y);
    let (a_lat, a_lon) = local.pt_to_latlon(leg.a);
    let (b_lat, b_lon) = local.pt_to_latlon(leg.b);
    // the rows' altitudes above the held ground (terrain legs)
    let (za, zb) = (
        leg.above_a + residual(a_lat, a_lon),
        leg.above_b + residual(b_lat, b_lon),
    );
    let n = ((len / step).ceil() as usize).max(1);
    let mut lowest: Option<(f64, Pt)> = None;
    let mut worst_off: Option<(f64, f64, Pt)> = None;
    for k in 0..=n {
        let t = k as f64 / n as f64;
        let w = Pt {
            x: leg.a.x + (leg.b.x - leg.a.x) * t,
            y: leg.a.y + (leg.b.y - leg.a.y) * t,
        };
        let (lat, lon) = local.pt_to_latlon(w);
        let Some(g) = dem.elevation(lat, lon) else {
            continue;
        };
        let above = if leg.terrain {
            za + (zb - za) * t - residual(lat, lon)
        } else {
            leg.amsl_a + (leg.amsl_b - leg.amsl_a) * t - g
        };
        if lowest.is_none_or(|(h, _)| above < h) {
            lowest = Some((above, w));
        }
        if let (true, Some((h, _))) = (leg.spraying, spray) {
            let off = above - h;
            if off.abs() > tol + 1e-6 && worst_off.is_none_or(|(o, _, _)| off.abs() > o.abs()) {
                worst_off = Some((off, above, w));
            }
        }
    }
    let place = |w: Pt| {
        let (lat, lon) = local.pt_to_latlon(w);
        format!("({lat:.7}, {lon:.7})")
    };
    let rows = if leg.a == leg.b {
        format!("row {} (in place)", leg.to_row)
    } else {
        format!("the leg from row {} to row {}", leg.from_row, leg.to_row)
    };
    let mut out = Vec::new();
    if let Some((h, w)) = lowest.filter(|(h, _)| *h < -1e-6) {
        out.push(format!(
            "{rows}: {:.1} m below the ground at {}",
            -h,
            place(w)
        ));
    }
    // below the ground says it all; otherwise how far off the spray height
    if let (Some((off, above, w)), Some((h, from)), true) = (worst_off, spray, out.is_empty()) {
        out.push(format!(
            "{rows}, pump on: {above:.1} m above the ground at {}, {:.1} m {} the spray height {h:.1} m (tolerance {tol:.1} m; {from})",
            place(w),
            off.abs(),
            if off > 0.0 { "over" } else { "under" },
        ));
    }
    out
}
