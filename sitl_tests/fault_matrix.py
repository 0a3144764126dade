"""The fault matrix: each link fault the mock autopilot injects alone, with
the seed of its random draws. The end-to-end test (test_e2e.py) runs each
once per personality with these seeds; tools/stress_faults.py runs each
many times, a new seed for every run."""

from __future__ import annotations

FAULTS = {
    "loss-up": ["--loss-up", "0.2"],
    "loss-down": ["--loss-down", "0.2"],
    "dup": ["--dup", "0.1"],
    "delay-jitter": ["--delay-ms", "40", "--jitter-ms", "30"],
    "reorder": ["--reorder", "0.2", "--jitter-ms", "10"],
}

# the seed each fault's draws start from in the end-to-end test
SEEDS = {"loss-up": 3, "loss-down": 3, "dup": 3, "delay-jitter": 3, "reorder": 3}

PERSONALITIES = ["ardupilot", "px4"]


def pump_method(personality: str) -> str:
    return "actuator" if personality == "px4" else "servo"
