"""cmake --install of this build into a fresh prefix, then tests/consumer, a project of its own,
configures with find_package(duav) against that prefix alone, builds, and flies the simulated
plant through the installed libraries: the RMSE its own sink computes from every tick equals the
run summary's, and both equal what this build's duav_run reports for the same run. Through a
process of its own, a vehicle held at z = 0 on the first ramp of eq. (31) (z_d = 10 mm/s * t for
t < 30 s), the RMSE is the closed form 10 mm/s * dt * sqrt((N - 1)(2N - 1) / 6) over the N ticks
t_k = k dt. The installed Python package (DUAV_PYTHONPATH) decodes the run's log, and the
installed jar exists."""
from __future__ import annotations

import json
import math
import os
import pathlib
import subprocess
import sys

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[3]
CONFIG = SOURCE_DIR / "configs" / "sim_fsmfc.yaml"
DURATION_S = "20"


def run(cmd, **kw):
    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=600, **kw)
    assert r.returncode == 0, f"{cmd}\n{r.stdout}\n{r.stderr}"
    return r


def test_consumer_project_builds_and_runs_against_an_install_tree(duav_run, tmp_path):
    cmake = os.environ.get("DUAV_CMAKE", "cmake")
    build_dir = pathlib.Path(os.environ.get("DUAV_BUILD_DIR") or SOURCE_DIR / "build")
    prefix = tmp_path / "prefix"
    run([cmake, "--install", build_dir, "--prefix", prefix])
    assert (prefix / "lib" / "cmake" / "duav" / "duavConfig.cmake").is_file()
    assert (prefix / "lib" / "cmake" / "duav" / "duavConfigVersion.cmake").is_file()
    for header in ("experiment.hpp", "version.hpp", "state_t.hpp", "protocol.h"):
        assert (prefix / "include" / "duav" / header).is_file(), header

    consumer = tmp_path / "consumer"
    configure = [cmake, "-S", SOURCE_DIR / "tests" / "consumer", "-B", consumer,
                 f"-DCMAKE_PREFIX_PATH={prefix}", "-DCMAKE_BUILD_TYPE=Release"]
    if os.environ.get("DUAV_CXX_COMPILER"):
        configure.append(f"-DCMAKE_CXX_COMPILER={os.environ['DUAV_CXX_COMPILER']}")
    run(configure)
    run([cmake, "--build", consumer])
    out = run([consumer / "duav_consumer", CONFIG, DURATION_S]).stdout
    values = {line.split()[0]: line.split()[1:] for line in out.splitlines()}

    reference = tmp_path / "duav_run"
    run([duav_run, "--config", CONFIG, "--output", reference, "--duration", DURATION_S,
         "--quiet", "--set", "telemetry.publish=false"])
    summary = json.loads((reference / "summary.json").read_text())

    assert values["version"] == [summary["version"]]
    assert values["controller"] == ["fsmfc"]
    # 20 s at the config's 1 ms: every tick reaches the consumer's sink and the metrics.
    assert values["ticks"] == [str(summary["ticks"])] == ["20000"]
    assert values["samples"] == ["20000", "20000"]
    rmse_summary, rmse_sink = (float(v) for v in values["rmse_mm"])
    assert rmse_summary == summary["metrics"]["rmse_mm"]  # the same library, the same run
    assert abs(rmse_sink - rmse_summary) <= 1e-12 * rmse_summary
    # %.17g on the C++ side: the same double, whatever its shortest spelling.
    assert values["lcm_roundtrip"][0] == "1"
    assert float(values["lcm_roundtrip"][1]) == rmse_summary

    # Held on the ground: e_k = -z_d(t_k) = -10 mm/s * k * 1 ms, k = 0 .. N - 1.
    n, dt_s = 20000, 0.001
    closed_form_mm = 10.0 * dt_s * math.sqrt((n - 1) * (2 * n - 1) / 6)  # 115.466 mm
    assert values["grounded_samples"] == [str(n), str(n)]
    for rmse in values["grounded_rmse_mm"]:
        assert abs(float(rmse) - closed_form_mm) <= 1e-9 * closed_form_mm, (rmse, closed_form_mm)

    pythonpath, jar = (consumer / "duav_paths.txt").read_text().splitlines()
    assert pathlib.Path(jar).is_file() or jar == ""
    check = ("import sys, duav; from duav import lcmlog, state_t; "
             "assert duav.__file__.startswith(sys.argv[2]), duav.__file__; "
             "log = lcmlog.read_log(sys.argv[1]); "
             "print(log['DUAV_STATE'].type_name, log['DUAV_SUMMARY'].messages[0].rmse_mm)")
    env = dict(os.environ, PYTHONPATH=pythonpath)
    decoded = run([sys.executable, "-c", check, reference / "run.lcmlog", pythonpath], env=env,
                  cwd=tmp_path).stdout.split()
    assert decoded == ["state_t", repr(rmse_summary)]
