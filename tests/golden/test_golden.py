"""The tools' results, dataset for dataset, against the committed golden hashes (golden.py).

A failure lists every dataset whose bytes changed. If the change is meant (a new default, a fixed
bug), run `tests/golden/golden.py regenerate`, review `git diff tests/golden/hashes.txt` and commit
it with the change, saying why the results moved."""
import os
import pathlib

import pytest

import golden

BIN = pathlib.Path(os.environ.get("GRANULAR_BIN", golden.ROOT / "build" / "bin"))

# Environment variables that once steered the engine's numerics. None may change an output now:
# every numerical choice is an option, recorded in the file's provenance.
FORMER_VARIABLES = {
    "GRANULAR_FIRE_CYCLE": "3", "GRANULAR_FIRE_FLOOR": "0.9", "GRANULAR_FIRE_HEAVY": "0.3",
    "GRANULAR_FIRE_DT_MAX": "0.9", "GRANULAR_FIRE_DT0": "0.4", "GRANULAR_FIRE_ALPHA0": "0.3",
    "GRANULAR_FIRE_NDELAY": "17", "GRANULAR_FIRE_DEBUG": "2", "GRANULAR_TOTAL_HISTORY": "1",
    "GRANULAR_PREDICT": "0.9", "GRANULAR_NO_GEOMETRIC": "1", "GRANULAR_ORDER_FROM": "10",
    "GRANULAR_FRICTIONLESS_CONSOLIDATION": "1", "GRANULAR_SLICE_CUT": "0.2", "GRANULAR_ENGINE_DEBUG": "1",
    "GRANULAR_ENGINE_DEBUG_LS": "1", "GRANULAR_ELASTIC_FALLBACK": "1",
}


def check(got, expected):
    diff = golden.compare(expected, got)
    assert not diff, "\n".join(diff[:40]) + f"\n({len(diff)} differences; see tests/golden/golden.py)"


def test_every_tool_gives_the_golden_results(tmp_path):
    for name in ("pack", "shuffle", "compact", "deform", "conduct", "rdf"):
        assert (BIN / name).exists(), f"{BIN / name} is missing: build first (make)"
    check(golden.run_cases(BIN, tmp_path), golden.read_hashes())


def test_former_environment_variables_change_nothing(tmp_path):
    env = dict(os.environ, **FORMER_VARIABLES)
    cases = {"pack3d", "pack2d", "compact3d", "compact2d", "compact3d_mu", "triaxial3d_mu05", "shear2d_mu03",
             "triaxial3d_frictionless"}
    got = golden.run_cases(BIN, tmp_path, env=env, only=cases)
    expected = {k: v for k, v in golden.read_hashes().items() if k.split(" ", 1)[0] in cases}
    check(got, expected)


def test_the_recorded_command_line_regenerates_every_file(tmp_path):
    """Each output's provenance is a recipe: its command line, run again on the same inputs, writes
    the same datasets (the resumed run's file records its first command; its resumes are listed
    apart, so it is left out)."""
    import h5py
    import shlex
    import shutil
    import subprocess

    first = tmp_path / "first"
    first.mkdir()
    expected = golden.run_cases(BIN, first)
    for name, steps, files in golden.CASES:
        if any(s[0] == "@interrupt" for s in steps):
            continue
        for fname in files:
            with h5py.File(first / fname) as f:
                command = f["parameters/provenance"].attrs["command_line"]
            command = command.decode() if isinstance(command, bytes) else command
            again = tmp_path / f"again_{name}"
            again.mkdir()
            for p in first.glob("*.h5"):
                if p.name != fname:
                    shutil.copy(p, again / p.name)
            p = subprocess.run(shlex.split(command), cwd=again, capture_output=True, text=True, timeout=900)
            assert p.returncode == 0, f"{command}: {p.stderr}"
            got = {f"{name} {fname}:{ds}": h for ds, h in golden.dataset_hashes(again / fname).items()}
            check(got, {k: v for k, v in expected.items() if k.startswith(f"{name} {fname}:")})
