//! `sprayplan watch`: follow a sortie in flight beside the pilot's ground
//! station, switch the pump off when the sortie is interrupted, report the
//! points done. The rules live in `link::follow`; this file fills the
//! follower's mission, prints, and maps the end to an exit status.
//!
//! The seam for the job file (issue 8/9): [`watch`] takes a [`Sortie`] (the
//! mission's rows, or none to read it back, and the point ids) and calls
//! `on_event` for every event, so the caller can record `PointDone` in its
//! job (an error from it ends the watch with that error).

use super::link_cmds::{link_failure, load, options, runtime, LinkArgs};
use super::{bad_input, failure, CliResult, Failure};
use anyhow::anyhow;
use clap::Args;
use sprayplan::link::driver::watch::{WatchEnd, WatchOptions};
use sprayplan::link::driver::Link;
use sprayplan::link::engine::{Flavour, Operation, Time};
use sprayplan::link::follow::{
    Confirmation, Event, FollowMission, OffReason, PointState, PumpProbe, Status,
};
use sprayplan::link::items;
use sprayplan::mission::{cmd, MissionItem, MissionType};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::time::Duration;

#[derive(Args, Debug)]
pub struct WatchArgs {
    #[command(flatten)]
    pub link: LinkArgs,
    /// The mission the vehicle flies (.waypoints, .plan); default: read it back from the vehicle.
    #[arg(long, value_name = "FILE", conflicts_with = "job")]
    pub mission: Option<PathBuf>,
    /// Follow a sortie of this job file and record in it what was sprayed.
    #[arg(long, value_name = "JOB.json")]
    pub job: Option<PathBuf>,
    /// The job's sortie (default: the sortie last uploaded).
    #[arg(long, value_name = "K", requires = "job")]
    pub sortie: Option<usize>,
    /// Give up when the vehicle sends nothing for this many seconds.
    #[arg(long, value_name = "S", default_value_t = 30.0)]
    pub link_dead_s: f64,
    /// Answer the vehicle's terrain requests from this DEM during the flight (ArduPilot).
    #[arg(long, value_name = "FILE")]
    pub dem: Option<PathBuf>,
}

/// What to follow: the CLI fills it from `--mission`, or (with `--job`) from
/// a job's sortie. The OFF command is the mission's own pump-OFF item.
#[derive(Clone, Debug, Default)]
pub struct Sortie {
    /// The mission's rows (row 0 home, as a file holds them); `None`: read
    /// back the mission the vehicle holds.
    pub rows: Option<Vec<MissionItem>>,
    /// The spray points' ids in mission order (default `#1`, `#2`, ...).
    pub ids: Option<Vec<String>>,
    /// For messages: the file or sortie.
    pub what: String,
    /// An area job's planned strip ends and lead
    /// ([`sprayplan::link::follow::planned_ends`]): where
    /// a stretch flown as one leg to its lead-out ends its strip.
    pub strip_ends: Option<(Vec<(f64, f64)>, f64)>,
}

pub fn run(args: WatchArgs) -> CliResult {
    if let Some(job_path) = args.job.clone() {
        return run_job(&args, &job_path);
    }
    let sortie = match &args.mission {
        Some(p) => Sortie {
            rows: Some(load(p, args.dem.as_deref())?.mission),
            ids: None,
            what: p.display().to_string(),
            strip_ends: None,
        },
        None => Sortie {
            rows: None,
            ids: None,
            what: "the vehicle's mission".to_string(),
            strip_ends: None,
        },
    };
    watch(&args, sortie, &mut |_| Ok(())).map(|_| ())
}

/// `watch --job`: the sortie's mission and ids from the job; each point done
/// is written to the job file at once (whole or not at all), and the
/// sortie's end (flown, or interrupted) when the vehicle has landed.
fn run_job(args: &WatchArgs, job_path: &std::path::Path) -> CliResult {
    use super::fsio::write_atomic;
    let (mut job, index, file) = super::link_cmds::job_sortie_for(job_path, args.sortie)?;
    let set = load(&file, None)?;
    let ids = job
        .sortie(index)
        .map(|s| s.points.clone())
        .unwrap_or_default();
    // an area sortie: metres of its strip to places on the coverage path
    let area = match job.sortie(index).and_then(|s| s.area) {
        Some(a) => {
            let problem = job
                .problem()
                .map_err(|e| bad_input(anyhow!("{}: {e}", job_path.display())))?;
            let cov = sprayplan::coverage::plan_area(&problem)
                .map_err(|e| bad_input(anyhow!("{}: {e}", job_path.display())))?;
            let ends = sprayplan::link::follow::planned_ends(
                &cov,
                &sprayplan::geodesy::LocalFrame::new(problem.origin),
            );
            let strip = FollowMission::from_items(&set.mission, None)
                .map(|m| m.with_strip_ends(&ends, cov.lead_m).strip_m())
                .map_err(|e| bad_input(anyhow!("{}: sortie {index}: {e}", job_path.display())))?;
            Some((a, cov, strip, ends))
        }
        None => None,
    };
    let sortie = Sortie {
        rows: Some(set.mission),
        ids: Some(ids),
        what: format!("{} sortie {index}", job_path.display()),
        strip_ends: area
            .as_ref()
            .map(|(_, cov, _, ends)| (ends.clone(), cov.lead_m)),
    };
    let mut record = |e: &Event| -> Result<(), Failure> {
        if let (Event::AreaSprayed { strip_m, .. }, Some((a, cov, strip, _))) = (e, &area) {
            let to = area_pos(a, cov, *strip, *strip_m);
            if job.record_area_sprayed(index, to) {
                write_atomic(job_path, job.to_json().as_bytes()).map_err(failure)?;
            }
        }
        if let Event::PointDone { id, t, .. } = e {
            let at = format!(
                "{} (vehicle link t = {:.1} s)",
                humantime::format_rfc3339_seconds(std::time::SystemTime::now()),
                t.as_secs_f64()
            );
            if job.mark_done(id, &at) {
                write_atomic(job_path, job.to_json().as_bytes()).map_err(failure)?;
            }
        }
        Ok(())
    };
    let result = watch(args, sortie, &mut record);
    // the job as recorded so far (points written as they were done)
    let text = super::fsio::read_text(job_path).map_err(bad_input)?;
    let mut job = sprayplan::job::Job::from_json(&text)
        .map_err(|e| bad_input(anyhow!("{}: {e}", job_path.display())))?;
    if let Ok(end) = &result {
        if end.finished {
            job.end_sortie(index, Some(secs(end.status.flown)));
            write_atomic(job_path, job.to_json().as_bytes()).map_err(failure)?;
            if !args.link.quiet && !args.link.json {
                let state = job.sortie(index).map(|s| s.state.name()).unwrap_or("?");
                eprintln!("{}: sortie {index} recorded as {state}", job_path.display());
            }
        }
    }
    result.map(|_| ())
}

/// Metre `rel` of an area sortie's strip (of `strip` m in its mission) as
/// a place on the job's coverage path: the sortie's interval scaled onto
/// the mission's own strip (the waypoints' centimetre rounding), its end
/// exactly at the interval's end.
pub(crate) fn area_pos(
    a: &sprayplan::job::AreaInterval,
    cov: &sprayplan::coverage::Coverage,
    strip: f64,
    rel: f64,
) -> sprayplan::job::AreaPos {
    if strip <= 0.0 || rel >= strip - 1e-6 {
        return a.to;
    }
    let span = a.to.strip_m - a.from.strip_m;
    let s = a.from.strip_m + (rel / strip).clamp(0.0, 1.0) * span;
    if s <= a.from.strip_m {
        return a.from;
    }
    let p = sprayplan::sortie::area::Line::new(cov).pos(s, false);
    let r3 = |v: f64| (v * 1000.0).round() / 1000.0;
    sprayplan::job::AreaPos {
        path_m: r3(p.path_m),
        swath: p.swath,
        along_m: r3(p.along_m),
        strip_m: r3(p.strip_m),
    }
}

fn secs_m(m: f64) -> f64 {
    (m * 1000.0).round() / 1000.0
}

fn secs(t: Time) -> f64 {
    (t.as_secs_f64() * 1000.0).round() / 1000.0
}

fn event_json(e: &Event) -> serde_json::Value {
    use serde_json::json;
    match e {
        Event::Vehicle {
            t,
            mode,
            auto,
            armed,
        } => json!({"event": "vehicle", "t": secs(*t), "mode": mode, "auto": auto, "armed": armed}),
        Event::Current { t, seq } => json!({"event": "current", "t": secs(*t), "seq": seq}),
        Event::Reached { t, seq } => json!({"event": "reached", "t": secs(*t), "seq": seq}),
        Event::PointDone { point, id, seq, t } => {
            json!({"event": "point_done", "t": secs(*t), "point": id, "index": point, "seq": seq})
        }
        Event::PointCutShort {
            point,
            id,
            seq,
            t,
            why,
        } => {
            json!({"event": "point_cut_short", "t": secs(*t), "point": id, "index": point, "seq": seq, "why": why})
        }
        Event::PumpOffSent { t, reason, attempt } => {
            let mut v = json!({"event": "pump_off_sent", "t": secs(*t), "attempt": attempt});
            match reason {
                OffReason::LeftAuto { mode } => {
                    v["reason"] = json!("left_auto");
                    v["mode"] = json!(mode);
                }
                OffReason::Disarmed => v["reason"] = json!("disarmed"),
                OffReason::LinkLost { silent } => {
                    v["reason"] = json!("link_lost");
                    v["silent_s"] = json!(secs(*silent));
                }
            }
            v
        }
        Event::PumpOffConfirmed {
            t,
            by,
            after,
            attempts,
        } => json!({"event": "pump_off_confirmed", "t": secs(*t), "by": match by {
            Confirmation::Ack => "ack",
            Confirmation::Output => "output",
        }, "after_s": secs(*after), "attempts": attempts}),
        Event::PumpOffRefused { t, result } => {
            json!({"event": "pump_off_refused", "t": secs(*t), "result": result})
        }
        Event::PumpOffUnconfirmed { t, since, attempts } => {
            json!({"event": "pump_off_unconfirmed", "t": secs(*t), "since": secs(*since), "attempts": attempts})
        }
        Event::LinkLost { t, silent } => {
            json!({"event": "link_lost", "t": secs(*t), "silent_s": secs(*silent)})
        }
        Event::LinkBack { t, after } => {
            json!({"event": "link_back", "t": secs(*t), "after_s": secs(*after)})
        }
        Event::Finished { t } => json!({"event": "finished", "t": secs(*t)}),
        Event::AreaSprayed { t, strip_m } => {
            json!({"event": "area_sprayed", "t": secs(*t), "strip_m": secs_m(*strip_m)})
        }
    }
}

/// One line for the operator, or `None` for events only `--json` shows.
fn event_text(e: &Event) -> Option<String> {
    Some(match e {
        Event::Vehicle {
            t, mode, armed, ..
        } => format!(
            "{:8.3} s  vehicle {mode}, {}",
            secs(*t),
            if *armed { "armed" } else { "disarmed" }
        ),
        Event::PointDone { id, t, .. } => format!("{:8.3} s  point {id} done", secs(*t)),
        Event::PointCutShort { id, t, why, .. } => {
            format!("{:8.3} s  point {id}: dwell cut short ({why}); it is not done", secs(*t))
        }
        Event::PumpOffSent { t, reason, attempt } => {
            let why = match reason {
                OffReason::LeftAuto { mode } => format!("the vehicle left AUTO for {mode}"),
                OffReason::Disarmed => "the vehicle disarmed".to_string(),
                OffReason::LinkLost { silent } => format!(
                    "the link was lost for {:.1} s with the pump on",
                    silent.as_secs_f64()
                ),
            };
            if *attempt > 1 && attempt % 10 != 0 {
                return None;
            }
            format!("{:8.3} s  pump OFF sent (try {attempt}): {why}", secs(*t))
        }
        Event::PumpOffConfirmed {
            t,
            by,
            after,
            attempts,
        } => format!(
            "{:8.3} s  pump OFF confirmed by the {} after {:.3} s ({attempts} tries)",
            secs(*t),
            match by {
                Confirmation::Ack => "vehicle's acknowledgement",
                Confirmation::Output => "output reading off",
            },
            after.as_secs_f64()
        ),
        Event::PumpOffRefused { t, result } => {
            format!("{:8.3} s  the vehicle refused the pump OFF ({result}); trying again", secs(*t))
        }
        Event::PumpOffUnconfirmed { t, since, attempts } => format!(
            "{:8.3} s  WARNING: PUMP OFF NOT CONFIRMED {:.1} s after the first try ({attempts} tries): the pump may still be spraying; still trying",
            secs(*t),
            t.saturating_sub(*since).as_secs_f64()
        ),
        Event::LinkLost { t, silent } => format!(
            "{:8.3} s  link lost: no heartbeat for {:.1} s",
            secs(*t),
            silent.as_secs_f64()
        ),
        Event::LinkBack { t, after } => format!(
            "{:8.3} s  link back after {:.1} s",
            secs(*t),
            after.as_secs_f64()
        ),
        Event::Finished { t } => format!("{:8.3} s  landed and disarmed", secs(*t)),
        Event::AreaSprayed { t, strip_m } => {
            format!("{:8.3} s  sprayed {strip_m:.1} m of the sortie's strip", secs(*t))
        }
        Event::Current { .. } | Event::Reached { .. } => return None,
    })
}

fn progress_text(s: &Status) -> String {
    let battery = match (s.battery_v, s.battery_pct) {
        (Some(v), Some(p)) => format!("{v:.1} V {p} %"),
        (Some(v), None) => format!("{v:.1} V"),
        (None, Some(p)) => format!("{p} %"),
        (None, None) => "?".to_string(),
    };
    let f = s.flown.as_secs();
    format!(
        "points {}/{} done{}  battery {battery}  flown {}:{:02}  {}{}{}",
        s.points_done,
        s.points_total,
        if s.points_cut > 0 {
            format!(", {} cut short", s.points_cut)
        } else {
            String::new()
        },
        f / 60,
        f % 60,
        s.mode.as_deref().unwrap_or("?"),
        if s.pump_on { "  pump on" } else { "" },
        if s.link_lost { "  LINK LOST" } else { "" },
    )
}

/// The pump's output for the methods whose OFF item does not name it: the
/// sprayer's `SERVOn_FUNCTION = 22` output, the PX4 output on "Peripheral via
/// Actuator Set n". Without the parameters, only the acknowledgement confirms.
async fn resolve_probe(link: &mut Link, m: &mut FollowMission) -> Result<(), Failure> {
    if m.off.command == cmd::DO_SPRAYER {
        let names: Vec<String> = (1..=32).map(|n| format!("SERVO{n}_FUNCTION")).collect();
        let v = link.read_params(&names).await.map_err(link_failure)?;
        if let Some(n) =
            (1..=32u8).find(|n| v.get(&format!("SERVO{n}_FUNCTION")) == Some(&Some(22.0)))
        {
            let mm = link
                .read_params(&[format!("SERVO{n}_MIN"), format!("SERVO{n}_MAX")])
                .await
                .map_err(link_failure)?;
            let min = mm
                .get(&format!("SERVO{n}_MIN"))
                .copied()
                .flatten()
                .unwrap_or(1100.0);
            let max = mm
                .get(&format!("SERVO{n}_MAX"))
                .copied()
                .flatten()
                .unwrap_or(1900.0);
            m.probe = PumpProbe::Servo {
                channel: n,
                on: max,
                off: min,
            };
        }
        return Ok(());
    }
    if m.off.command != cmd::DO_SET_ACTUATOR || m.off.params[6] != 0.0 {
        return Ok(());
    }
    // the first actuator the OFF sets (NaN: unchanged), and its off value
    let Some((k, value)) = m.off.params[..6]
        .iter()
        .enumerate()
        .find_map(|(i, v)| (!v.is_nan()).then_some((i + 1, *v)))
    else {
        return Ok(());
    };
    let function = 300.0 + k as f32;
    let mut names: Vec<String> = (1..=8).map(|n| format!("PWM_MAIN_FUNC{n}")).collect();
    names.extend((1..=8).map(|n| format!("PWM_AUX_FUNC{n}")));
    let v = link.read_params(&names).await.map_err(link_failure)?;
    let found = (1..=8u8)
        .map(|n| (format!("PWM_MAIN_FUNC{n}"), n))
        .chain((1..=8u8).map(|n| (format!("PWM_AUX_FUNC{n}"), n + 8)))
        .find(|(name, _)| v.get(name) == Some(&Some(function)));
    if let Some((_, output)) = found {
        let pwm = |x: f32| 1000.0 + (x.clamp(-1.0, 1.0) + 1.0) * 500.0;
        // the mission's level nearest the OFF (a variable-rate mission's
        // lowest zone level), else the other end of the range
        let on = m
            .on_nearest_off
            .unwrap_or(if value <= 0.0 { 1.0 } else { -1.0 });
        m.probe = PumpProbe::Actuator {
            output,
            on: pwm(on),
            off: pwm(value),
        };
    }
    Ok(())
}

/// Follows one sortie; `on_event` sees every event (a job records `PointDone`).
pub fn watch(
    args: &WatchArgs,
    sortie: Sortie,
    on_event: &mut dyn FnMut(&Event) -> Result<(), Failure>,
) -> Result<WatchEnd, Failure> {
    let opts = options(&args.link)?;
    if !(args.link_dead_s.is_finite() && args.link_dead_s >= 1.0 && args.link_dead_s <= 3600.0) {
        return Err(bad_input(anyhow!(
            "--link-dead-s: {} is not a number of seconds between 1 and 3600",
            args.link_dead_s
        )));
    }
    let Sortie {
        rows,
        ids,
        what,
        strip_ends,
    } = sortie;
    let dem = args
        .dem
        .as_deref()
        .map(super::link_cmds::read_dem)
        .transpose()?;
    let quiet = args.link.quiet;
    let json = args.link.json;
    let rt = runtime()?;
    let end = rt.block_on(async {
        let mut link = Link::connect(opts).await.map_err(link_failure)?;
        let flavour = link.vehicle.flavour;
        if let Some(dem) = dem {
            link.serve_terrain(Box::new(dem));
        }
        let held = match rows {
            Some(rows) => items::to_wire(flavour, MissionType::Mission, &rows),
            None => {
                link.run(Operation::Download(MissionType::Mission), &mut |_, _| {})
                    .await
                    .map_err(link_failure)?
                    .items
            }
        };
        let mut m = FollowMission::from_items(&held, ids.as_deref())
            .map_err(|e| bad_input(anyhow!("{what}: {e}")))?;
        if let Some((ends, lead)) = &strip_ends {
            m = m.with_strip_ends(ends, *lead);
        }
        resolve_probe(&mut link, &mut m).await?;
        if !quiet && !json {
            let what_sprays = if m.spans.is_empty() {
                format!("{} spray points", m.points.len())
            } else {
                format!(
                    "{} sprayed stretches ({:.0} m of strip)",
                    m.spans.len(),
                    m.strip_m()
                )
            };
            eprintln!(
                "watching {what_sprays} of {what} on {} (system {}); pump output: {}",
                match flavour {
                    Flavour::ArduPilot => "ardupilot",
                    Flavour::Px4 => "px4",
                    Flavour::Generic => "a generic autopilot",
                },
                link.vehicle.peer.system,
                match m.probe {
                    PumpProbe::None =>
                        "not reported (the OFF's acknowledgement confirms it)".to_string(),
                    PumpProbe::Servo { channel, .. } =>
                        format!("SERVO_OUTPUT_RAW output {channel}"),
                    PumpProbe::Relay { instance } => format!("RELAY_STATUS relay {instance}"),
                    PumpProbe::Actuator { output, .. } =>
                        format!("ACTUATOR_OUTPUT_STATUS output {output}"),
                }
            );
        }
        let bar = (!quiet && !json && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new_spinner();
            b.enable_steady_tick(Duration::from_millis(200));
            b
        });
        let cfg = link.follow_config();
        let wopts = WatchOptions {
            link_dead: Duration::from_secs_f64(args.link_dead_s),
            ..WatchOptions::default()
        };
        let mut hook_error: Option<Failure> = None;
        let end = link
            .watch(m, cfg, wopts, &mut |e, s| {
                if let Some(e) = e {
                    if json {
                        say!("{}", event_json(e));
                    } else if !quiet {
                        if let Some(line) = event_text(e) {
                            match &bar {
                                Some(b) => b.println(line),
                                None => eprintln!("{line}"),
                            }
                        }
                    }
                    if hook_error.is_none() {
                        if let Err(f) = on_event(e) {
                            hook_error = Some(f);
                        }
                    }
                }
                if let Some(b) = &bar {
                    b.set_message(progress_text(s));
                }
            })
            .await
            .map_err(link_failure)?;
        if let Some(b) = &bar {
            b.finish_and_clear();
        }
        if let Some(f) = hook_error {
            return Err(f);
        }
        Ok::<_, Failure>((end, link.follow_config()))
    });
    let (end, _) = end?;
    report(args, &end)?;
    Ok(end)
}

fn report(args: &WatchArgs, end: &WatchEnd) -> CliResult {
    let ids = |want: PointState| -> Vec<usize> {
        end.states
            .iter()
            .enumerate()
            .filter(|(_, s)| **s == want)
            .map(|(k, _)| k)
            .collect()
    };
    let (done, cut, left) = (
        ids(PointState::Done),
        ids(PointState::CutShort),
        ids(PointState::NotDone),
    );
    if args.link.json {
        say!(
            "{}",
            serde_json::json!({
                "event": "end",
                "finished": end.finished,
                "interrupted": end.interrupted,
                "link_dead": end.link_dead,
                "off_unconfirmed": end.off_unconfirmed,
                "points_done": done.len(),
                "points_cut_short": cut.len(),
                "points_not_done": left.len(),
                "flown_s": secs(end.status.flown),
            })
        );
    } else if !args.link.quiet {
        eprintln!(
            "{} of {} points done, {} cut short, {} not done; flown {:.0} s",
            done.len(),
            end.states.len(),
            cut.len(),
            left.len(),
            end.status.flown.as_secs_f64()
        );
    }
    if end.off_unconfirmed {
        return Err(failure(anyhow!(
            "PUMP OFF NEVER CONFIRMED: the vehicle did not acknowledge the pump OFF and its output did not read off; the pump may still be spraying"
        )));
    }
    if end.link_dead {
        return Err(failure(anyhow!(
            "{}: no message from the vehicle for {} s; stopped watching before it landed",
            args.link.connect,
            args.link_dead_s
        )));
    }
    Ok(())
}
