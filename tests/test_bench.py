"""Each script in bench/ runs at a tiny size and prints its JSON, so a benchmark cannot rot
unnoticed; and the fit keys bench_fit.py measures (precision, compile) fail in one line."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

import pytest
from typer.testing import CliRunner

from vaimitate.cli import CONFIGS, app

BENCH = Path(__file__).resolve().parents[1] / "bench"


def script(name: str) -> ModuleType:
    """A bench/ script as a module (bench/ is no package); its main() takes argv."""
    spec = importlib.util.spec_from_file_location(name, BENCH / f"{name}.py")
    assert spec and spec.loader
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def printed_json(out: str) -> dict[str, Any]:
    """The JSON object a bench prints before its ratio lines."""
    return json.JSONDecoder().raw_decode(out[out.index("{") :])[0]


def test_every_bench_script_has_a_smoke_test() -> None:
    tested = {
        "bench_collect",
        "bench_fit",
        "bench_nav",
        "bench_planner",
        "bench_drive",
        "bench_motion",
        "bench_main",
        "bench_evaluate",
    }
    assert {p.stem for p in BENCH.glob("*.py")} == tested


@pytest.mark.slow
def test_bench_collect_runs(capsys: pytest.CaptureFixture[str]) -> None:
    script("bench_collect").main(["--steps", "40"])
    out = capsys.readouterr().out
    res = printed_json(out)
    for key in ("bare_steps_per_s", "collect_1_worker_steps_per_s", "speedup_2_vs_1_workers"):
        assert res[key] > 0, key
    assert res["gzip1_bytes_per_transition"] > 0 and res["gzip3_bytes_per_transition"] > 0
    assert 0 < res["ratio_collect_vs_bare"] and "ratio collect/bare" in out


def test_bench_planner_runs(capsys: pytest.CaptureFixture[str]) -> None:
    res = script("bench_planner").main(["--episodes", "default"])
    out = capsys.readouterr().out
    assert printed_json(out)["files"]["default"]["paths"] == 4
    assert res["bearing_s"] > 0 and res["max_s"] > 0 and "all: ratio bearing/max" in out


def test_bench_motion_runs(capsys: pytest.CaptureFixture[str]) -> None:
    res = script("bench_motion").main(["--moves", "6"])
    out = capsys.readouterr().out
    assert res == printed_json(out) and res["moves"] == 6
    for key in ("move", "step"):
        assert res[f"kinematic_ms_per_{key}"] > 0 and res[f"dynamic_ms_per_{key}"] > 0
        assert res[f"ratio_{key}_dynamic_vs_kinematic"] > 0
    assert "per step (move + render): ratio dynamic/kinematic" in out


@pytest.mark.slow
def test_bench_fit_runs(tiny_dataset: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # compile is left out here: compiling takes a minute on 2 cores (it is measured for real)
    args = ["--data", str(tiny_dataset), "--config", str(CONFIGS / "fit" / "tiny.yaml")]
    # in this process: each phase's own subprocess would start Lightning again (~8 s a phase)
    args += ["--batches", "2", "--warmup", "0", "--phases", "bare,ours,ours_bf16", "--in-process"]
    script("bench_fit").main(args)
    out = capsys.readouterr().out
    res = printed_json(out)
    assert res["ratio_fit_vs_bare"] > 0
    if "error" in res["ours_bf16"]:
        # a CPU without bf16 kernels (oneDNN has no bf16 LSTM there): the bench says so
        assert "primitive" in res["ours_bf16"]["error"] and "bf16: failed:" in out
        return
    assert res["ratio_bf16_vs_eager"] > 0
    for phase in ("bare", "ours", "ours_bf16"):
        assert res[phase]["window_steps_per_s"] > 0 and res[phase]["peak_rss_mb"] > 0
    for phase in ("ours", "ours_bf16"):
        assert res[phase]["global_steps"] == res["ours"]["global_steps"] > 0
        assert 0 <= res[phase]["val/policy_acc"] <= 1 and res[phase]["val/loss"] > 0
    assert "window-steps/s: ratio" in out and "bf16 " in out


@pytest.mark.slow
def test_bench_nav_runs(
    tiny_dataset: Path, tiny_checkpoints: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["--checkpoint", str(tiny_checkpoints["ours"]), "--data", str(tiny_dataset)]
    script("bench_nav").main([*args, "--views", "5"])
    out = capsys.readouterr().out
    res = printed_json(out)
    assert res["frames"] > 0 and res["ms_per_view"] > 0 and res["bare_ms_per_view"] > 0
    assert res["ratio_build_vs_bare"] > 0 and "per view: ratio nav/bare" in out
    assert res["map_s"] >= 0 and "metric map:" in out
    assert res["map_cached_s"] >= 0 and res["agent_build_cached_s"] > 0


@pytest.mark.slow
def test_bench_drive_runs(
    tiny_dataset: Path, tiny_checkpoints: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["--checkpoint", str(tiny_checkpoints["ours"]), "--data", str(tiny_dataset)]
    res = script("bench_drive").main([*args, "--trials", "2", "--views", "5"])
    out = capsys.readouterr().out
    assert res == printed_json(out) and res["lattice_states"] > 0
    assert res["reset_s"] > 0 and res["bare_reset_s"] > 0 and res["ms_per_view"] > 0
    assert "per view: ratio map/macro" in out


def test_bad_precision_is_one_line(tiny_dataset: Path, tmp_path: Path) -> None:
    args = ["fit", "--data", str(tiny_dataset), "--config", "tiny", "--runs", str(tmp_path)]
    res = CliRunner().invoke(app, [*args, "--set", "precision=fp16"])
    assert res.exit_code == 2
    assert res.output.strip() == "error: unknown precision 'fp16' (valid: 32-true, bf16-mixed)"


@pytest.mark.slow
def test_compile_failure_is_one_line(tiny_dataset: Path, tmp_path: Path) -> None:
    # no C++ compiler, and an empty inductor cache so that nothing compiled before is reused
    env = {**os.environ, "CXX": "no-such-cc", "TORCHINDUCTOR_CACHE_DIR": str(tmp_path / "ind")}
    args = ["--data", str(tiny_dataset), "--config", "tiny", "--set", "compile=true"]
    proc = subprocess.run(
        [sys.executable, "-m", "vaimitate", "fit", *args, "--runs", str(tmp_path)],
        capture_output=True,
        text=True,
        env=env,
    )
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    # the compiler is tried first: before the Trainer (no "GPU available" line) and the run folder
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("error: compile=true failed (InductorError: InvalidCxxCompiler")
    assert not list(tmp_path.glob("*/config.yaml"))


@pytest.mark.slow
def test_bench_main_runs_the_job_and_prints_its_times(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    args = ["--steps", "600", "--config", "tiny", "--trials", "1", "--work", str(tmp_path / "m")]
    res = script("bench_main").main([*args, "--set", "max_steps=3", "--set", "min_path=1"])
    out = capsys.readouterr().out
    assert set(res["seconds"]) == {"collect", "fit", "evaluate"} and all(
        v > 0 for v in res["seconds"].values()
    )
    assert res["total_s"] == pytest.approx(sum(res["seconds"].values()), abs=0.2)
    assert "ratio to the 25-min goal" in out and res["successes"]


@pytest.mark.slow
def test_bench_evaluate_runs(
    tiny_checkpoints: dict[str, Path], capsys: pytest.CaptureFixture[str]
) -> None:
    args = [str(tiny_checkpoints["ours"]), "--episodes", "default", "--trials", "1"]
    res = script("bench_evaluate").main([*args, "--set", "max_steps=2", "--set", "min_path=1"])
    assert res and "ratio" in capsys.readouterr().out
