//! The sortie table `plan` and `resume` print: one row per sortie and the
//! job time with its turnarounds, as a model ([`SortieTable`]) and its
//! lines.

use super::{point_ids, Planned};
use crate::sortie::PathPos;

/// `12m34s`, or `1h02m03s` from an hour, rounded to the second.
pub fn fmt_duration(s: f64) -> String {
    let total = s.round().max(0.0) as u64;
    if total >= 3600 {
        format!("{}h{:02}m{:02}s", total / 3600, total / 60 % 60, total % 60)
    } else {
        format!("{}m{:02}s", total / 60, total % 60)
    }
}

/// What an area table's row says a sortie sprays.
#[derive(Clone, Debug, PartialEq)]
pub enum Sprays {
    /// Its part of the coverage path.
    Path { from: PathPos, to: PathPos },
    /// Spray points (a spot sortie after the area's), by id.
    Points(Vec<String>),
}

/// One sortie of the table.
#[derive(Clone, Debug, PartialEq)]
pub struct SortieRow {
    pub index: usize,
    /// Spray points (the spot table's column).
    pub points: usize,
    pub litres: f64,
    pub distance_m: f64,
    /// Predicted flight time, takeoff to disarm.
    pub flight_s: f64,
    /// Endurance minus the flight time, when the endurance is known.
    pub margin_s: Option<f64>,
    pub items: usize,
    /// An area job's column (None in a spot job's table).
    pub sprays: Option<Sprays>,
}

/// The sorties of a planned job as a table.
#[derive(Clone, Debug, PartialEq)]
pub struct SortieTable {
    /// An area job's table (its sprays column, no points column).
    pub area: bool,
    pub rows: Vec<SortieRow>,
    /// The flight times plus the turnarounds.
    pub job_time_s: f64,
    pub turnaround_s: f64,
}

impl SortieTable {
    /// The table of a planned job.
    pub fn of(p: &Planned) -> SortieTable {
        let problem = &p.problem;
        let rows = p
            .sorties
            .sorties
            .iter()
            .map(|s| SortieRow {
                index: s.index,
                points: s.points.len(),
                litres: s.litres,
                distance_m: s.distance_m,
                flight_s: s.predicted_s,
                margin_s: problem.vehicle.endurance_s.map(|e| e - s.predicted_s),
                items: s.items,
                sprays: p.area.as_ref().map(|a| {
                    match a.sorties.iter().find(|x| x.index == s.index) {
                        Some(x) => Sprays::Path {
                            from: x.from,
                            to: x.to,
                        },
                        None => Sprays::Points(point_ids(problem, &s.points)),
                    }
                }),
            })
            .collect();
        SortieTable {
            area: p.area.is_some(),
            rows,
            job_time_s: p.sorties.job_time_s,
            turnaround_s: p.problem.vehicle.turnaround_s,
        }
    }

    /// The table's lines: header, one per sortie, the job time.
    pub fn lines(&self) -> Vec<String> {
        let mut lines = Vec::with_capacity(self.rows.len() + 2);
        if self.area {
            lines.push(format!(
                "{:>6}  {:>8}  {:>10}  {:>11}  {:>14}  {:>5}  sprays (coverage path m; stretch:m along)",
                "sortie", "litres", "distance", "flight time", "battery margin", "items"
            ));
        } else {
            lines.push(format!(
                "{:>6}  {:>6}  {:>8}  {:>10}  {:>11}  {:>14}  {:>5}",
                "sortie", "points", "litres", "distance", "flight time", "battery margin", "items"
            ));
        }
        for r in &self.rows {
            let margin = match r.margin_s {
                Some(m) => format!("{m:.0} s"),
                None => "-".to_string(),
            };
            if self.area {
                let sprays = match &r.sprays {
                    Some(Sprays::Path { from, to }) => format!(
                        "{:.1}..{:.1} ({}:{:.1} .. {}:{:.1})",
                        from.path_m,
                        to.path_m,
                        from.swath + 1,
                        from.along_m,
                        to.swath + 1,
                        to.along_m
                    ),
                    Some(Sprays::Points(ids)) => format!("spray points {}", ids.join(" ")),
                    None => String::new(),
                };
                lines.push(format!(
                    "{:>6}  {:>8.2}  {:>8.0} m  {:>11}  {:>14}  {:>5}  {sprays}",
                    r.index,
                    r.litres,
                    r.distance_m,
                    fmt_duration(r.flight_s),
                    margin,
                    r.items,
                ));
            } else {
                lines.push(format!(
                    "{:>6}  {:>6}  {:>8.2}  {:>8.0} m  {:>11}  {:>14}  {:>5}",
                    r.index,
                    r.points,
                    r.litres,
                    r.distance_m,
                    fmt_duration(r.flight_s),
                    margin,
                    r.items
                ));
            }
        }
        lines.push(self.job_time_line());
        lines
    }

    /// The last line: the job time with its turnarounds.
    pub fn job_time_line(&self) -> String {
        let n = self.rows.len();
        if n == 1 {
            format!(
                "job time {}: the flight time of its one sortie",
                fmt_duration(self.job_time_s)
            )
        } else {
            format!(
                "job time {}: the flight times of {} sorties + {} turnaround{} of {} s",
                fmt_duration(self.job_time_s),
                n,
                n.saturating_sub(1),
                if n == 2 { "" } else { "s" },
                self.turnaround_s
            )
        }
    }
}
