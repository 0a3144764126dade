"""End to end: a job of several sorties, planned with `plan --job` and
uploaded sortie by sortie with `upload --job`, each verified by the mock."""

from __future__ import annotations

import json
from pathlib import Path

from missionlib import assert_same_items, read_waypoints
from test_e2e import FAST_LINK, ROOT, ok, one_line_error, sp

SCENARIO = ROOT / "missions" / "paper-30.json"
# 30 points of 2-3 s at 10 L/min fill a 4 L tank three times
JOB_FLAGS = ["--tank-l", "4", "--flow-lpm", "10", "--iterations", "30", "--seed", "3"]


def plan_job(bin_path, tmp_path):
    job = tmp_path / "job.json"
    ok(sp(bin_path, "plan", SCENARIO, *JOB_FLAGS, "-o", tmp_path / "m.waypoints", "--job", job,
          "--report", tmp_path / "report.json", timeout=120))
    return job, json.loads(job.read_text())


def test_a_three_sortie_job_goes_up_sortie_by_sortie_each_verified(sprayplan_bin, mock, tmp_path):
    job, j = plan_job(sprayplan_bin, tmp_path)
    assert [s["index"] for s in j["sorties"]] == [1, 2, 3]
    ids = [p for s in j["sorties"] for p in s["points"]]
    assert sorted(ids) == sorted(p["id"] for p in j["points"]) and len(set(ids)) == 30
    assert all(s["litres"] <= 4.0 + 1e-9 for s in j["sorties"])
    report = json.loads((tmp_path / "report.json").read_text())
    assert [s["points"] for s in report["sorties"]] == [s["points"] for s in j["sorties"]]
    assert report["order"] == ids
    m = mock("--personality", "ardupilot")
    for k in (1, 2, 3):
        ok(sp(sprayplan_bin, "upload", "--job", job, "--sortie", k, "--connect", m.url, "--quiet", *FAST_LINK,
              timeout=90))
        rows = read_waypoints(str(tmp_path / f"m-s{k}.waypoints"))
        assert_same_items(m.store()["mission"], rows, f"sortie {k}")
        assert json.loads(job.read_text())["last_uploaded"] == k
    # without --sortie: the first sortie still planned (none is flown yet)
    ok(sp(sprayplan_bin, "upload", "--job", job, "--connect", m.url, "--quiet", *FAST_LINK, timeout=90))
    assert_same_items(m.store()["mission"], read_waypoints(str(tmp_path / "m-s1.waypoints")), "sortie 1")


def test_a_changed_sortie_file_or_job_is_refused_before_any_upload(sprayplan_bin, tmp_path):
    job, j = plan_job(sprayplan_bin, tmp_path)
    s2 = tmp_path / "m-s2.waypoints"
    s2.write_text(s2.read_text().replace("\t19\t", "\t16\t", 1))
    p = sp(sprayplan_bin, "upload", "--job", job, "--sortie", "2", "--connect", "udpout:127.0.0.1:9",
           "--quiet", timeout=30)
    assert p.returncode == 2
    assert "no longer matches the job" in one_line_error(p)
    p = sp(sprayplan_bin, "upload", "--job", job, "--sortie", "7", "--connect", "udpout:127.0.0.1:9", timeout=30)
    assert p.returncode == 2 and "the job has sorties 1..=3" in one_line_error(p)
    j["scenario"]["text"] = j["scenario"]["text"].replace("443.5", "443.6")
    job.write_text(json.dumps(j))
    p = sp(sprayplan_bin, "upload", "--job", job, "--connect", "udpout:127.0.0.1:9", timeout=30)
    assert p.returncode == 2 and "does not match its sha256" in one_line_error(p)


def test_uploading_a_scenario_that_needs_sorties_points_to_plan_job(sprayplan_bin, tmp_path):
    scenario = tmp_path / "big.json"
    s = json.loads(SCENARIO.read_text())
    s["vehicle"]["tank_l"] = 4
    s["vehicle"]["flow_lpm"] = 10
    s["planner"] = {"iterations": 20}
    scenario.write_text(json.dumps(s))
    p = sp(sprayplan_bin, "upload", scenario, "--connect", "udpout:127.0.0.1:9", timeout=60)
    assert p.returncode == 2
    assert "--job" in one_line_error(p)
