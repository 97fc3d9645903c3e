"""duav_run's help as a user reads it: every mode has its own page, reached by --help MODE and by
the mode's own option with --help, exits 0, names what each option takes, gives examples that
name real files and the exit codes, and fits 80 columns without splitting a word."""
import re
import subprocess

import pytest


def run(duav_run, *args, cwd=None):
    return subprocess.run([str(duav_run), *map(str, args)], capture_output=True, text=True,
                          timeout=30, cwd=cwd)


def overview_modes(duav_run):
    r = run(duav_run, "--help")
    assert r.returncode == 0, r.stderr
    section = r.stdout.split("\nModes", 1)[1].split("\n\n", 1)[0]
    names = re.findall(r"^  (\S+) {2,}", section, flags=re.M)
    return r.stdout, names


def test_overview_lists_every_mode(duav_run):
    text, names = overview_modes(duav_run)
    assert names == ["simulation", "compare", "sweep", "identify", "tune-zn", "rig"]
    for usage in ("--config FILE", "--compare FILE...", "--sweep FILE", "--hw DEVICE",
                  "--identify[=FILE]", "--tune-zn[=FILE]"):
        assert f"duav_run {usage}" in text
    assert "Exit codes:" in text and "130" in text


def mode_pages(duav_run):
    """(name, the argv that asks for its page by the mode's own option)."""
    _, names = overview_modes(duav_run)
    pages = []
    for name in names:
        first = run(duav_run, "--help", name).stdout.splitlines()[0]
        trigger = re.match(r"duav_run (--\S+)? ?\(", first)
        assert trigger, first
        pages.append((name, [trigger.group(1)] if trigger.group(1) else ["--config", "x.yaml"]))
    return pages


def test_every_mode_has_its_own_help(duav_run, source_dir, tmp_path):
    pages = mode_pages(duav_run)
    assert len(pages) == 6
    for name, argv in pages:
        by_name = run(duav_run, "--help", name, cwd=tmp_path)
        assert by_name.returncode == 0, (name, by_name.stderr)
        # `duav_run --sweep --help` is help on the sweep, not --help taken as the sweep FILE.
        by_option = run(duav_run, *argv, "--help", cwd=tmp_path)
        assert by_option.returncode == 0, (argv, by_option.stderr)
        assert by_option.stdout == by_name.stdout, argv
        assert run(duav_run, f"--help={name}").stdout == by_name.stdout
        text = by_name.stdout
        for heading in ("Usage:", "options:", "Options of every mode:", "Examples:",
                        "Exit codes:"):
            assert heading in text, (name, heading)
        for code in ("0", "1", "2", "130"):
            assert re.search(rf"^  {code} +\S", text, flags=re.M), (name, code)
        # Placeholders name what an option takes; Boost's anonymous "arg" is gone.
        assert not re.search(r"\barg\b", text), name
        assert "(=" not in text, name
        for line in text.splitlines():
            assert len(line) <= 80, (name, line)
        # Examples name files that exist (braces are the shell's).
        examples = text.split("Examples:", 1)[1].split("Exit codes:", 1)[0]
        paths = re.findall(r"configs/[\w/.{},*-]+\.yaml", examples)
        assert paths, name
        for path in paths:
            braces = re.match(r"(.*)\{(.*)\}(.*)", path)
            expanded = ([braces.group(1) + p + braces.group(3) for p in braces.group(2).split(",")]
                        if braces else [path])
            for p in expanded:
                assert (source_dir / p).exists(), (name, p)
    assert not any(tmp_path.iterdir())


def test_a_path_is_never_split_across_lines(duav_run):
    """Every word of an option's description stays whole: the paths of the source appear
    unbroken (Boost's own layout broke configs/experiments/identi fy_*.yaml)."""
    text = run(duav_run, "--help", "identify").stdout
    assert "configs/experiments/identify_*.yaml" in text
    text = run(duav_run, "--help", "tune-zn").stdout
    assert "configs/experiments/tune_zn_*.yaml" in text


def test_help_for_an_unknown_mode_is_bad_input(duav_run):
    r = run(duav_run, "--help", "frobnicate")
    assert r.returncode == 2 and "no such mode" in r.stderr


@pytest.mark.parametrize("value", ["-1", "9223372036854775808", "18446744073709551616", "1e3",
                                   "", "+5"])
def test_seed_must_be_a_whole_unsigned_number(duav_run, source_dir, tmp_path, value):
    out = tmp_path / "out"
    r = run(duav_run, "--config", source_dir / "configs/sim_pid.yaml", "--seed", value,
            "--output", out, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    # run.seed's range; never the wrapped 18446744073709551615.
    assert "from 0 to 9223372036854775807" in r.stderr and "--seed" in r.stderr
    assert not out.exists()


def test_seed_reaches_the_run(duav_run, source_dir, tmp_path):
    import json
    out = tmp_path / "out"
    r = run(duav_run, "--config", source_dir / "configs/sim_pid.yaml", "--seed",
            "9223372036854775807", "--duration", "0.5", "--output", out, "--quiet")
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "summary.json").read_text())["seed"] == 9223372036854775807


@pytest.mark.parametrize("args, message", [
    (["--threads", "2"], "--threads does not apply to a simulation (it is an option of --sweep)"),
    (["--no-plots"], "--no-plots does not apply to a simulation (it is an option of --compare)"),
    (["stray"], "an argument that belongs to no option"),
    (["--max-runs", "-1"], "not a whole number"),
])
def test_misplaced_options_are_bad_input(duav_run, source_dir, tmp_path, args, message):
    r = run(duav_run, "--config", source_dir / "configs/sim_pid.yaml", *args, cwd=tmp_path)
    assert r.returncode == 2, r.stderr
    assert message in r.stderr
    assert not any(tmp_path.iterdir())


@pytest.mark.parametrize("signal_name, code", [("SIGINT", 130), ("SIGTERM", 143)])
def test_a_stopped_run_exits_128_plus_the_signal(duav_run, source_dir, tmp_path, signal_name,
                                                  code):
    """The exit codes the help gives: the run lands, writes its record, then exits 128 + N."""
    import json
    import signal
    import time
    out = tmp_path / "out"
    proc = subprocess.Popen([str(duav_run), "--config", source_dir / "configs/sim_pid.yaml",
                             "--realtime", "10", "--duration", "100", "--output", out, "--quiet",
                             "--set", "telemetry.publish=false"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(1.0)
    proc.send_signal(getattr(signal, signal_name))
    _, stderr = proc.communicate(timeout=30)
    assert proc.returncode == code, stderr
    assert "stop requested" in json.loads((out / "summary.json").read_text())["outcome"]
