"""Every tool: usage, version, exit codes and one-line errors, refusal to overwrite."""
import re

import h5py
import pytest

from conftest import run

TOOLS = ["pack", "shuffle", "compact", "deform", "conduct", "rdf"]


@pytest.mark.parametrize("name", TOOLS)
def test_help_prints_the_usage_and_exits_0(name):
    p = run(name, "--help", check=False)
    assert p.returncode == 0, p.stderr
    assert f"Usage: {name} " in p.stdout and "--out" in p.stdout and "--version" in p.stdout
    assert p.stderr == ""


@pytest.mark.parametrize("name", TOOLS)
def test_version_prints_the_tool_and_its_version_and_exits_0(name):
    p = run(name, "--version", check=False)
    assert p.returncode == 0, p.stderr
    line, = p.stdout.splitlines()
    assert re.fullmatch(rf"{name} \d+\.\d+\.\d+ \(\S+\)", line), line
    assert p.stderr == ""


@pytest.mark.parametrize("name", TOOLS)
@pytest.mark.parametrize("wrong", [["--sed", "1"], ["--sed=1"], ["-Z"]])
def test_a_wrong_option_is_one_line_naming_it_and_exit_2(tmp, name, wrong):
    """Named even where a required option or input is missing too (CLI11 reports those first)."""
    out = tmp / "x.h5"
    p = run(name, *wrong, "--out", out, check=False)
    option = wrong[0].split("=")[0]
    assert p.returncode == 2, p.stderr
    assert p.stderr == f"{name}: unknown option {option} (see --help)\n"
    assert p.stdout == "" and not out.exists()


def test_an_extra_argument_is_named(tmp):
    p = run("pack", "--n", "10", "--phi", "0.3", "extra", "--out", tmp / "x.h5", check=False)
    assert p.returncode == 2
    assert p.stderr == "pack: unexpected argument extra (see --help)\n"


@pytest.mark.parametrize(
    "args, code, needle",
    [
        (["--dim", "4", "--n", "10", "--phi", "0.3"], 2, "--dim 4"),
        (["--phi", "0.3"], 2, "--n or --radii is required"),
        (["--n", "0", "--phi", "0.3"], 2, "--n 0"),
        (["--n", "10", "--phi", "1.5"], 2, "--phi"),
        (["--n", "10", "--phi", "0"], 2, "--phi"),
        (["--radii", "1:2,x", "--phi", "0.3"], 2, "--radii"),
        (["--radii", "-1:3", "--phi", "0.3"], 2, "radius must be > 0"),
        (["--n", "200", "--phi", "0.55"], 1, "reached phi"),
        (["--n", "10", "--phi", "0.3", "--bogus"], 2, "bogus"),
    ],
)
def test_pack_bad_input(tmp, args, code, needle):
    out = tmp / "x.h5"
    p = run("pack", *args, "--out", out, check=False)
    assert p.returncode == code, p.stderr
    assert needle in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1, p.stderr
    assert p.stderr.startswith("pack: ")
    assert not out.exists()


def test_pack_refuses_to_overwrite(tmp):
    out = tmp / "a.h5"
    run("pack", "--n", "20", "--phi", "0.2", "--out", out)
    before = out.read_bytes()
    p = run("pack", "--n", "30", "--phi", "0.2", "--out", out, check=False)
    assert p.returncode == 4 and "exists" in p.stderr
    assert out.read_bytes() == before
    run("pack", "--n", "30", "--phi", "0.2", "--out", out, "--force")
    with h5py.File(out) as f:
        assert f["particles/trajectory/radius"].shape == (30,)


def test_pack_unwritable_directory(tmp):
    p = run("pack", "--n", "20", "--phi", "0.2", "--out", "/nonexistent-dir/a.h5", check=False)
    assert p.returncode == 4 and "does not exist" in p.stderr


def test_shuffle_bad_inputs(tmp):
    (tmp / "text.h5").write_text("hello")
    for path, needle in [(tmp / "missing.h5", "no such file"), (tmp / "text.h5", "not an HDF5 file")]:
        p = run("shuffle", path, "--out", tmp / "o.h5", check=False)
        assert p.returncode == 3 and needle in p.stderr, p.stderr
        assert not (tmp / "o.h5").exists()
    with h5py.File(tmp / "alien.h5", "w") as f:
        f["x"] = [1, 2, 3]
    p = run("shuffle", tmp / "alien.h5", "--out", tmp / "o.h5", check=False)
    assert p.returncode == 3 and "granular_schema" in p.stderr


def test_shuffle_is_a_new_realization_of_the_same_problem(tmp):
    run("pack", "--dim", "2", "--n", "132", "--phi", "0.43", "--seed", "1", "--out", tmp / "a.h5")
    run("shuffle", tmp / "a.h5", "--seed", "2", "--out", tmp / "b.h5")
    run("shuffle", tmp / "a.h5", "--seed", "2", "--out", tmp / "c.h5")
    with h5py.File(tmp / "a.h5") as a, h5py.File(tmp / "b.h5") as b, h5py.File(tmp / "c.h5") as c:
        g = "particles/trajectory/"
        assert (a[g + "box/edges/value"][()] == b[g + "box/edges/value"][()]).all()
        assert (a[g + "radius"][()] == b[g + "radius"][()]).all()
        assert (a[g + "position/value"][()] != b[g + "position/value"][()]).any()
        assert (b[g + "position/value"][()] == c[g + "position/value"][()]).all()  # seeded
        prov = b["parameters/provenance"].attrs
        assert prov["tool"] == "shuffle" and "a.h5" in prov["parents"][0]
        assert "pack" in prov["parent_provenance"][0]


def test_shuffle_autocorrelation_table(tmp):
    p = run("shuffle", "--autocorrelation", "--length", "50", "--trials", "500", "--out", tmp / "f.csv",
            "--speed-out", tmp / "s.csv")
    # one info line, as every tool writes, naming what was written
    line, = p.stderr.splitlines()
    assert line.startswith("shuffle: ") and f"-> {tmp / 'f.csv'}" in line and str(tmp / "s.csv") in line
    lines = (tmp / "f.csv").read_text().splitlines()
    assert lines[0].startswith("shuffles,riffle_mean")
    assert len(lines) == 22
    assert "std::shuffle" in (tmp / "s.csv").read_text()
