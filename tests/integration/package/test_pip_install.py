"""pip install of the duav Python package into a fresh virtual environment, then `import duav`
decodes a run.lcmlog that duav_run wrote, and the installed duav-plot draws its columns.

The package is installed from a copy of just the files the package build needs (pyproject.toml,
setup.py, README.md, python/, lcmtypes/), without the LCM modules an editable install leaves in
python/duav/, so the build itself must run lcm-gen. Offline and fast: the fresh environment sees
the project's .venv through a .pth line for its dependencies (lcm, numpy, matplotlib, pyyaml) and
the build's (setuptools, wheel, lcm-gen), hence --no-index --no-build-isolation; the package
itself lands in the fresh environment, which the test checks. A user's plain `pip install .`
fetches the build requirements of pyproject.toml instead."""
from __future__ import annotations

import json
import os
import pathlib
import shutil
import subprocess
import sys
import sysconfig
import textwrap

SOURCE_DIR = pathlib.Path(__file__).resolve().parents[3]
PACKAGE_FILES = ["pyproject.toml", "setup.py", "README.md", "python", "lcmtypes"]


def run(cmd, **kw):
    r = subprocess.run([str(c) for c in cmd], capture_output=True, text=True, timeout=300, **kw)
    assert r.returncode == 0, f"{cmd}\n{r.stdout}\n{r.stderr}"
    return r


def test_pip_install_into_a_fresh_venv_decodes_a_run(duav_run, tmp_path):
    source = tmp_path / "src"
    source.mkdir()
    for name in PACKAGE_FILES:
        path = SOURCE_DIR / name
        if path.is_dir():
            shutil.copytree(path, source / name,
                            ignore=shutil.ignore_patterns("*_t.py", "__pycache__", "*.egg-info"))
        else:
            shutil.copy2(path, source / name)
    assert not list((source / "python" / "duav").glob("*_t.py"))

    venv = tmp_path / "venv"
    # Without a pip of its own (ensurepip takes most of the time): the project's pip installs
    # into it (pip --python).
    run([sys.executable, "-m", "venv", "--without-pip", venv])
    python = venv / "bin" / "python"
    site = pathlib.Path(run([python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"])
                        .stdout.strip())
    (site / "duav-deps.pth").write_text(sysconfig.get_path("purelib") + "\n")
    run([sys.executable, "-m", "pip", "--python", python, "install", "-q", "--no-index",
         "--no-build-isolation", source])

    out = tmp_path / "run"
    run([duav_run, "--config", SOURCE_DIR / "configs" / "sim_fsmfc.yaml", "--output", out,
         "--duration", "2", "--quiet", "--set", "telemetry.publish=false"])
    summary = json.loads((out / "summary.json").read_text())

    check = textwrap.dedent(f"""
        import pathlib, sys
        import duav
        from duav import lcmlog, state_t
        assert pathlib.Path(duav.__file__).is_relative_to({str(site)!r}), duav.__file__
        log = lcmlog.read_log({str(out / "run.lcmlog")!r})
        state = log["DUAV_STATE"]
        assert log.unknown == {{}}
        assert state.type_name == state_t.__name__
        summary = log["DUAV_SUMMARY"].messages[0]
        print(len(state), summary.ticks, repr(summary.rmse_mm), float(state.t_s[-1]))
    """)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH",)}
    r = run([python, "-c", check], cwd=tmp_path, env=env)
    count, ticks, rmse, t_end = r.stdout.split()
    # 2 s logged at the config's telemetry.rate_hz = 100: t = 0, 0.01, ..., 1.99 s.
    assert int(ticks) == summary["ticks"]
    assert float(rmse) == summary["metrics"]["rmse_mm"]
    assert int(count) == 200
    assert abs(float(t_end) - 1.99) < 1e-9

    # The console script, with the telemetry field table shipped as package data.
    figures = tmp_path / "figures"
    run([venv / "bin" / "duav-plot", out, "--columns", "z_mm,z_d_mm,tau_u_applied_us", "-o", figures],
        env=dict(env, MPLBACKEND="Agg", MPLCONFIGDIR=str(tmp_path / "mpl")))
    manifest = json.loads((figures / "manifest.json").read_text())
    assert manifest["columns"]["axes"] == 2  # mm and us
    assert manifest["columns"]["lines"] == [2, 1]
