//! The tokio driver and the CLI against an in-process simulated vehicle over
//! real UDP on 127.0.0.1 (the vehicle is `link::sim::SimVehicle` behind a
//! socket). Every wait is bounded.

use mavlink::dialects::ardupilotmega::{
    MavAutopilot, MavMessage, MavModeFlag, MavState, MavType, HEARTBEAT_DATA,
};
use sprayplan::link::driver::{Link, LinkOptions};
use sprayplan::link::engine::{Flavour, Operation, Timing};
use sprayplan::link::sim::{SimVehicle, VehicleConfig};
use sprayplan::link::wire::{frame_bytes, parse_frame};
use sprayplan::link::{items, verify};
use sprayplan::mission::{MissionItem, MissionType};
use std::net::UdpSocket;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What the simulated vehicle saw, returned when it stops.
struct Seen {
    vehicle: SimVehicle,
    /// (v1, message name) of every frame received.
    frames: Vec<(bool, &'static str)>,
}

struct FakeVehicle {
    port: u16,
    stop: Arc<AtomicBool>,
    /// Mission items received so far (live).
    items: Arc<AtomicUsize>,
    thread: std::thread::JoinHandle<Seen>,
}

impl FakeVehicle {
    /// A vehicle on 127.0.0.1:0; answers whoever sent last. `decoy` also sends
    /// heartbeats as another system that answers nothing.
    fn start(cfg: VehicleConfig, v1: bool, decoy: Option<u8>) -> FakeVehicle {
        Self::start_lossy(cfg, v1, decoy, 0.0)
    }

    /// As [`Self::start`], dropping each packet (both ways) with probability `loss`, seeded.
    fn start_lossy(cfg: VehicleConfig, v1: bool, decoy: Option<u8>, loss: f64) -> FakeVehicle {
        let sock = UdpSocket::bind("127.0.0.1:0").unwrap_or_else(|e| panic!("bind: {e}"));
        let port = sock.local_addr().map(|a| a.port()).unwrap_or(0);
        let stop = Arc::new(AtomicBool::new(false));
        let stop2 = Arc::clone(&stop);
        let items = Arc::new(AtomicUsize::new(0));
        let items2 = Arc::clone(&items);
        let thread = std::thread::spawn(move || serve(sock, cfg, v1, decoy, loss, &stop2, &items2));
        FakeVehicle {
            port,
            stop,
            items,
            thread,
        }
    }

    fn url(&self) -> String {
        format!("udpout:127.0.0.1:{}", self.port)
    }

    fn finish(self) -> Seen {
        self.stop.store(true, Ordering::Relaxed);
        self.thread
            .join()
            .unwrap_or_else(|_| panic!("vehicle thread panicked"))
    }
}

fn serve(
    sock: UdpSocket,
    cfg: VehicleConfig,
    v1: bool,
    decoy: Option<u8>,
    loss: f64,
    stop: &AtomicBool,
    items: &AtomicUsize,
) -> Seen {
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let _ = sock.set_read_timeout(Some(Duration::from_millis(2)));
    let id = (cfg.id.system, cfg.id.component);
    let mut v = SimVehicle::new(cfg);
    let origin = Instant::now();
    let mut peer = None;
    let mut seq = 0u8;
    let mut frames = Vec::new();
    let mut buf = [0u8; 2048];
    // Bounded: a test never waits on this thread for more than 30 s.
    while !stop.load(Ordering::Relaxed) && origin.elapsed() < Duration::from_secs(30) {
        if let Ok((n, from)) = sock.recv_from(&mut buf) {
            peer = Some(from);
            if loss > 0.0 && rng.random_bool(loss) {
                continue;
            }
            let mut rest = buf.get(..n).unwrap_or(&[]);
            while let Some((f, len)) = parse_frame(rest) {
                frames.push((f.v1, mavlink::Message::message_name(&f.msg)));
                if matches!(f.msg, MavMessage::MISSION_ITEM_INT(_)) {
                    items.fetch_add(1, Ordering::Relaxed);
                }
                let from = sprayplan::link::engine::Peer {
                    system: f.system,
                    component: f.component,
                };
                v.handle_message(origin.elapsed(), from, &f.msg);
                rest = rest.get(len..).unwrap_or(&[]);
            }
        }
        let now = origin.elapsed();
        if v.poll_timeout().is_some_and(|t| t <= now) {
            v.handle_timeout(now);
        }
        while let Some((_, m)) = v.poll_transmit() {
            let Some(p) = peer else { continue };
            if let (MavMessage::HEARTBEAT(_), Some(d)) = (&m, decoy) {
                let hb = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                    custom_mode: 0,
                    mavtype: MavType::MAV_TYPE_QUADROTOR,
                    autopilot: MavAutopilot::MAV_AUTOPILOT_ARDUPILOTMEGA,
                    base_mode: MavModeFlag::empty(),
                    system_status: MavState::MAV_STATE_STANDBY,
                    mavlink_version: 3,
                });
                let _ = sock.send_to(&frame_bytes(&hb, (d, 1), 0, v1), p);
            }
            seq = seq.wrapping_add(1);
            if loss > 0.0 && rng.random_bool(loss) {
                continue;
            }
            let _ = sock.send_to(&frame_bytes(&m, id, seq, v1), p);
        }
    }
    Seen { vehicle: v, frames }
}

fn spray(n: u16) -> Vec<MissionItem> {
    (0..n)
        .map(|i| MissionItem {
            seq: i,
            frame: if i == 0 { 0 } else { 3 },
            command: if i % 5 == 4 { 183 } else { 16 },
            current: 0,
            autocontinue: 1,
            param1: if i % 5 == 4 { 9.0 } else { 0.0 },
            param2: if i % 5 == 4 { 1900.0 } else { 0.0 },
            param3: 0.0,
            param4: 0.0,
            x: if i % 5 == 4 {
                0
            } else {
                473_977_420 + i32::from(i) * 100
            },
            y: if i % 5 == 4 {
                0
            } else {
                85_455_940 + i32::from(i) * 100
            },
            z: if i % 5 == 4 { 0.0 } else { 10.0 },
        })
        .collect()
}

fn options(url: String) -> LinkOptions {
    LinkOptions {
        url,
        target_system: None,
        mavlink1: false,
        heartbeat_timeout: Duration::from_secs(5),
        timing: Timing::default(),
        tlog: None,
    }
}

fn rt() -> tokio::runtime::Runtime {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn driver_uploads_and_reads_back_over_udp() {
    let fake = FakeVehicle::start(VehicleConfig::new(Flavour::ArduPilot), false, None);
    let file = spray(40);
    let held = rt().block_on(async {
        let mut link = Link::connect(options(fake.url()))
            .await
            .unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(link.vehicle.flavour, Flavour::ArduPilot);
        let wire = items::to_wire(Flavour::ArduPilot, MissionType::Mission, &file);
        let up = link
            .run(
                Operation::Upload(MissionType::Mission, wire),
                &mut |_, _| {},
            )
            .await;
        let up = up.unwrap_or_else(|e| panic!("{e}"));
        assert!(up.acknowledged);
        assert!(
            up.elapsed < Duration::from_secs(1),
            "40 items took {:?}",
            up.elapsed
        );
        let down = link
            .run(Operation::Download(MissionType::Mission), &mut |_, _| {})
            .await;
        down.unwrap_or_else(|e| panic!("{e}")).items
    });
    assert_eq!(
        verify::compare(Flavour::ArduPilot, MissionType::Mission, &file, &held),
        Ok(())
    );
    let seen = fake.finish();
    assert_eq!(seen.vehicle.stored(MissionType::Mission).len(), 40);
}

#[test]
fn no_heartbeat_names_the_url_and_the_wait() {
    let silent = UdpSocket::bind("127.0.0.1:0").unwrap_or_else(|e| panic!("{e}"));
    let port = silent.local_addr().map(|a| a.port()).unwrap_or(0);
    let url = format!("udpout:127.0.0.1:{port}");
    let mut o = options(url.clone());
    o.heartbeat_timeout = Duration::from_millis(300);
    let started = Instant::now();
    let e = rt().block_on(Link::connect(o)).err().map(|e| e.to_string());
    let e = e.unwrap_or_default();
    assert!(
        e.starts_with(&format!("no heartbeat from {url} within 0.3 s: ")),
        "{e}"
    );
    assert!(
        e.contains("another program") && e.contains("PX4 answers only the first ground station"),
        "{e}"
    );
    assert!(started.elapsed() < Duration::from_secs(2));
}

#[test]
fn mavlink1_vehicle_is_answered_in_mavlink1() {
    let fake = FakeVehicle::start(VehicleConfig::new(Flavour::ArduPilot), true, None);
    rt().block_on(async {
        let mut link = Link::connect(options(fake.url()))
            .await
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(link.vehicle.mavlink1);
        let wire = spray(6);
        let up = link
            .run(
                Operation::Upload(MissionType::Mission, wire),
                &mut |_, _| {},
            )
            .await;
        assert!(up.is_ok(), "{up:?}");
        let fence = link
            .run(
                Operation::Upload(MissionType::Fence, spray(3)),
                &mut |_, _| {},
            )
            .await;
        assert_eq!(
            fence.err().map(|e| e.to_string()),
            Some(
                "fence: mavlink 1 carries only missions; use mavlink 2 for fence and rally".into()
            )
        );
    });
    let seen = fake.finish();
    let mission: Vec<_> = seen
        .frames
        .iter()
        .filter(|(_, n)| n.starts_with("MISSION"))
        .collect();
    assert!(!mission.is_empty());
    assert!(
        mission.iter().all(|(v1, _)| *v1),
        "a mission frame went out in mavlink 2"
    );
}

#[test]
fn target_system_picks_the_vehicle_among_several() {
    let mut cfg = VehicleConfig::new(Flavour::Px4);
    cfg.id.system = 3;
    let fake = FakeVehicle::start(cfg, false, Some(7));
    rt().block_on(async {
        let mut o = options(fake.url());
        o.target_system = Some(3);
        let mut link = Link::connect(o).await.unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            (link.vehicle.peer.system, link.vehicle.flavour),
            (3, Flavour::Px4)
        );
        let wire: Vec<MissionItem> = spray(8).into_iter().filter(|i| i.command == 16).collect();
        let wire = items::to_wire(Flavour::Px4, MissionType::Mission, &wire);
        let up = link
            .run(
                Operation::Upload(MissionType::Mission, wire),
                &mut |_, _| {},
            )
            .await;
        assert!(up.is_ok(), "{up:?}");
    });
    fake.finish();
}

// ---- the command line ----

fn waypoints(items: &[MissionItem]) -> String {
    let mut s = String::from("QGC WPL 110\n");
    for it in items {
        s.push_str(&format!(
            "{}\t{}\t{}\t{}\t{}\t{}\t{}\t{}\t{:.7}\t{:.7}\t{:.6}\t{}\n",
            it.seq,
            u8::from(it.seq == 0),
            it.frame,
            it.command,
            it.param1,
            it.param2,
            it.param3,
            it.param4,
            f64::from(it.x) / 1e7,
            f64::from(it.y) / 1e7,
            it.z,
            it.autocontinue
        ));
    }
    s
}

fn sprayplan(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_sprayplan"))
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn mission_file(dir: &tempfile::TempDir, n: u16) -> String {
    let path = dir.path().join("m.waypoints");
    std::fs::write(&path, waypoints(&spray(n))).unwrap_or_else(|e| panic!("{e}"));
    path.display().to_string()
}

#[test]
fn cli_upload_verified_exits_0_with_a_json_summary() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let file = mission_file(&dir, 30);
    let fake = FakeVehicle::start(VehicleConfig::new(Flavour::ArduPilot), false, None);
    let (code, stdout, stderr) = sprayplan(&["upload", &file, "--connect", &fake.url(), "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value =
        serde_json::from_str(stdout.trim()).unwrap_or_else(|e| panic!("{e}: {stdout}"));
    assert_eq!(v["transfers"][0]["items"], 30);
    assert_eq!(v["transfers"][0]["verified"], true);
    assert_eq!(v["vehicle"]["autopilot"], "ardupilot");
    fake.finish();
}

#[test]
fn cli_corrupted_item_exits_1_naming_the_item() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let file = mission_file(&dir, 12);
    let mut cfg = VehicleConfig::new(Flavour::ArduPilot);
    cfg.corrupt = Some(6);
    let fake = FakeVehicle::start(cfg, false, None);
    let (code, _, stderr) = sprayplan(&["upload", &file, "--connect", &fake.url()]);
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.trim_end().ends_with("error: verify mission: item 6 (command 16) y is 85457540 on the vehicle, 85456540 was sent"),
        "{stderr}"
    );
    fake.finish();
}

#[test]
fn cli_check_params_refuses_before_any_item_is_sent() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let file = mission_file(&dir, 10);
    let mut cfg = VehicleConfig::new(Flavour::ArduPilot);
    cfg.params = vec![("SERVO9_FUNCTION".into(), 22.0)];
    let fake = FakeVehicle::start(cfg, false, None);
    let (code, _, stderr) =
        sprayplan(&["upload", &file, "--connect", &fake.url(), "--check-params"]);
    assert_eq!(code, 1, "{stderr}");
    assert!(
        stderr.contains("SERVO9_FUNCTION = 0")
            && stderr.contains("vehicle has SERVO9_FUNCTION = 22"),
        "{stderr}"
    );
    let seen = fake.finish();
    assert!(
        !seen.frames.iter().any(|(_, n)| n.starts_with("MISSION")),
        "a mission message went out"
    );
}

#[test]
fn cli_bad_input_exits_2_and_a_dead_link_exits_1() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let bad = dir.path().join("bad.waypoints");
    std::fs::write(&bad, "not a mission\n").unwrap_or_else(|e| panic!("{e}"));
    let bad = bad.display().to_string();
    let (code, _, stderr) = sprayplan(&["upload", &bad, "--connect", "udpout:127.0.0.1:9"]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.starts_with("error: ")
            && stderr.contains("bad.waypoints")
            && stderr.lines().count() == 1,
        "{stderr}"
    );
    let (code, _, stderr) = sprayplan(&[
        "upload",
        &mission_file(&dir, 3),
        "--connect",
        "udpout:127.0.0.1:9",
        "--types",
        "mission,moon",
    ]);
    assert_eq!(code, 2, "{stderr}");
    let silent = UdpSocket::bind("127.0.0.1:0").unwrap_or_else(|e| panic!("{e}"));
    let url = format!(
        "udpout:127.0.0.1:{}",
        silent.local_addr().map(|a| a.port()).unwrap_or(0)
    );
    let (code, _, stderr) = sprayplan(&[
        "upload",
        &mission_file(&dir, 3),
        "--connect",
        &url,
        "--heartbeat-timeout",
        "0.3",
    ]);
    assert_eq!(code, 1, "{stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "{stderr}");
    assert!(
        stderr.starts_with(&format!("error: no heartbeat from {url} within 0.3 s: "))
            && stderr.contains("another program"),
        "{stderr}"
    );
}

#[test]
fn cli_download_then_clear() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let file = mission_file(&dir, 9);
    let fake = FakeVehicle::start(VehicleConfig::new(Flavour::ArduPilot), false, None);
    let url = fake.url();
    let (code, _, stderr) = sprayplan(&["upload", &file, "--connect", &url, "--quiet"]);
    assert_eq!((code, stderr.as_str()), (0, ""));
    let out = dir.path().join("back.waypoints");
    let out_s = out.display().to_string();
    let (code, _, stderr) = sprayplan(&["download", "--connect", &url, "-o", &out_s]);
    assert_eq!(code, 0, "{stderr}");
    let text = std::fs::read_to_string(&out).unwrap_or_default();
    assert_eq!(
        text.lines().filter(|l| !l.trim().is_empty()).count(),
        10,
        "{text}"
    );
    let (code, stdout, stderr) =
        sprayplan(&["clear", "--connect", &url, "--type", "mission", "--json"]);
    assert_eq!(code, 0, "{stderr}");
    assert!(stdout.contains("\"cleared\":[\"mission\"]"), "{stdout}");
    let seen = fake.finish();
    // ArduPilot keeps its home row after a clear.
    assert_eq!(seen.vehicle.stored(MissionType::Mission).len(), 1);
}

fn plan_file(dir: &tempfile::TempDir, autopilot: sprayplan::scenario::model::Autopilot) -> String {
    use sprayplan::formats::{write_mission, MissionFormat};
    let vertex = |i: u16, command: u16| MissionItem {
        seq: i,
        param1: 4.0,
        x: 473_970_000 + i32::from(i % 2) * 5_000,
        y: 85_450_000 + i32::from(i / 2) * 5_000,
        ..MissionItem::new(0, command)
    };
    let set = sprayplan::mission::MissionSet {
        autopilot: Some(autopilot),
        mission: spray(11)
            .into_iter()
            .filter(|i| i.command == 16)
            .collect::<Vec<_>>(),
        fence: (0..4).map(|i| vertex(i, 5001)).collect(),
        rally: vec![MissionItem {
            frame: 3,
            z: 15.0,
            ..vertex(0, 5100)
        }],
    };
    let text = write_mission(&set, MissionFormat::Plan).unwrap_or_else(|e| panic!("{e}"));
    let path = dir.path().join("m.plan");
    std::fs::write(&path, text).unwrap_or_else(|e| panic!("{e}"));
    path.display().to_string()
}

#[test]
fn cli_plan_uploads_mission_fence_and_rally() {
    use sprayplan::scenario::model::Autopilot;
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let file = plan_file(&dir, Autopilot::ArduPilot);
    let fake = FakeVehicle::start(VehicleConfig::new(Flavour::ArduPilot), false, None);
    let (code, stdout, stderr) = sprayplan(&["upload", &file, "--connect", &fake.url(), "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value =
        serde_json::from_str(stdout.trim()).unwrap_or_else(|e| panic!("{e}: {stdout}"));
    let types: Vec<String> = v["transfers"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|t| t["type"].as_str().unwrap_or("").to_string())
                .collect()
        })
        .unwrap_or_default();
    assert_eq!(types, vec!["mission", "fence", "rally"]);
    let seen = fake.finish();
    assert_eq!(seen.vehicle.stored(MissionType::Fence).len(), 4);
    assert_eq!(seen.vehicle.stored(MissionType::Rally).len(), 1);
}

#[test]
fn cli_refuses_a_mission_made_for_the_other_autopilot_unless_forced() {
    use sprayplan::scenario::model::Autopilot;
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let file = plan_file(&dir, Autopilot::Px4);
    let fake = FakeVehicle::start(VehicleConfig::new(Flavour::ArduPilot), false, None);
    let (code, _, stderr) = sprayplan(&["upload", &file, "--connect", &fake.url()]);
    assert_eq!(code, 2, "{stderr}");
    assert!(
        stderr.contains("made for px4, the vehicle is ardupilot (use --force"),
        "{stderr}"
    );
    let (code, _, stderr) = sprayplan(&[
        "upload",
        &file,
        "--connect",
        &fake.url(),
        "--force",
        "--types",
        "mission",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let seen = fake.finish();
    assert!(
        seen.vehicle.stored(MissionType::Fence).is_empty(),
        "--types mission touched the fence"
    );
}

#[test]
fn cli_upload_survives_a_lossy_udp_link() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let file = mission_file(&dir, 150);
    let fake = FakeVehicle::start_lossy(VehicleConfig::new(Flavour::ArduPilot), false, None, 0.2);
    let (code, stdout, stderr) = sprayplan(&["upload", &file, "--connect", &fake.url(), "--json"]);
    assert_eq!(code, 0, "{stderr}");
    let v: serde_json::Value =
        serde_json::from_str(stdout.trim()).unwrap_or_else(|e| panic!("{e}: {stdout}"));
    assert_eq!(v["transfers"][0]["verified"], true);
    let ms = v["transfers"][0]["upload_ms"].as_u64().unwrap_or(u64::MAX);
    // A waiting uploader pays the vehicle's 1 s re-request for each of the ~50 losses.
    assert!(ms < 10_000, "upload took {ms} ms");
    let seen = fake.finish();
    assert_eq!(seen.vehicle.stored(MissionType::Mission).len(), 150);
}

#[test]
fn cli_ctrl_c_stops_cleanly_with_one_line_and_exit_1() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let file = mission_file(&dir, 50);
    let mut cfg = VehicleConfig::new(Flavour::ArduPilot);
    cfg.silent_after = Some(5);
    let fake = FakeVehicle::start(cfg, false, None);
    let child = std::process::Command::new(env!("CARGO_BIN_EXE_sprayplan"))
        .args(["upload", &file, "--connect", &fake.url()])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap_or_else(|e| panic!("{e}"));
    // Interrupt once the transfer runs (the signal handler is in place by then).
    let waiting = Instant::now();
    while fake.items.load(Ordering::Relaxed) < 6 && waiting.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(200));
    let killed = std::process::Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .map(|s| s.success());
    assert_eq!(killed.ok(), Some(true));
    let out = child.wait_with_output().unwrap_or_else(|e| panic!("{e}"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert_eq!(
        stderr.trim_end(),
        "error: interrupted (ctrl-c): upload cancelled"
    );
    fake.finish();
}

/// `upload` of a QGroundControl plan with a corridor scan (issue 18): the
/// vehicle stores the items QGroundControl generated inside it, in place,
/// and the read-back verifies them.
#[test]
fn cli_upload_of_a_qgc_corridor_scan_sends_the_items_generated_inside_it() {
    let plan = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/qgc_complex/corridor_scan.plan");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&plan).unwrap_or_default())
            .unwrap_or_else(|e| panic!("{e}"));
    let inner = v["mission"]["items"][1]["TransectStyleComplexItem"]["Items"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    let fake = FakeVehicle::start(VehicleConfig::new(Flavour::ArduPilot), false, None);
    let (code, stdout, stderr) = sprayplan(&[
        "upload",
        plan.to_str().unwrap_or(""),
        "--connect",
        &fake.url(),
        "--json",
    ]);
    assert_eq!(code, 0, "{stderr}");
    let out: serde_json::Value =
        serde_json::from_str(stdout.trim()).unwrap_or_else(|e| panic!("{e}: {stdout}"));
    // home, takeoff, the corridor's items, RTL
    let rows = 2 + inner.len() + 1;
    assert_eq!(out["transfers"][0]["items"], rows);
    assert_eq!(out["transfers"][0]["verified"], true);
    let seen = fake.finish();
    let stored = seen.vehicle.stored(MissionType::Mission);
    assert_eq!(stored.len(), rows);
    for (k, it) in inner.iter().enumerate() {
        let got = &stored[2 + k];
        assert_eq!(u64::from(got.command), it["command"].as_u64().unwrap_or(0));
        if got.command == 16 {
            let lat = it["params"][4].as_f64().unwrap_or(0.0);
            assert_eq!(got.x, (lat * 1e7).round() as i32, "row {}", 2 + k);
        }
    }
}
