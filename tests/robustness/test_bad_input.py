"""Bad input for every tool: missing, empty, truncated, non-HDF5, alien, wrong-schema,
wrong-kind and wrong-dimension files, hand-edited states (h5py) and out-of-range or contradictory
options. Each must give ONE stderr line `tool: message` naming the problem, the documented exit
code (docs/file-format.md: 2 options, 3 input, 4 output), no output file (nor a temporary one), and leave the
input byte-identical with the same mtime."""
import shutil

import h5py
import numpy as np
import pytest

from conftest import READERS, assert_refused, copy_edit, fingerprint, replace, run

T = "particles/trajectory/"
C = "connectivity/contacts/"


def base_args(name, inp):
    """Arguments that make `name` succeed on a valid input `inp` (apart from --out)."""
    return {
        "shuffle": [inp, "--seed", 1],
        "compact": [inp, "--phi", 0.84, "--log-level", "warn"],
        "deform": [inp, "--mode", "simple-shear", "--strain", 0.001, "--increment", 1e-3, "--threads", 1],
        "conduct": [inp],
        "rdf": [inp, "--rmax", 1.5, "--bins", 10],
    }[name]


def refused(name, inp, out, code, needles, extra=()):
    fp = {inp: fingerprint(inp)} if inp.exists() else {}
    p = run(name, *base_args(name, inp), *extra, "--out", out, check=False)
    return assert_refused(p, name, code, needles, out, fp)


# ---------------------------------------------------------------- broken files ----------------

def _truncated(src, dst):
    b = src.read_bytes()
    dst.write_bytes(b[: len(b) // 2])


def _alien(src, dst):
    with h5py.File(dst, "w") as f:
        f["x"] = [1, 2, 3]


def _schema_from_the_future(src, dst):
    copy_edit(src, dst, lambda f: f.attrs.modify("granular_schema", 99))


def _empty(src, dst):
    dst.write_bytes(b"")


def _text(src, dst):
    dst.write_text("position,radius\n1,2\n")


def _header_only(src, dst):
    dst.write_bytes(src.read_bytes()[:512])


BROKEN = {
    "empty": (_empty, ["not an HDF5", "empty", "truncated"]),
    "text": (_text, ["not an HDF5"]),
    "truncated": (_truncated, ["truncated", "corrupt", "cannot", "not an HDF5"]),
    "header-only": (_header_only, ["truncated", "corrupt", "cannot", "not an HDF5"]),
    "alien-hdf5": (_alien, ["granular_schema"]),
    "schema-99": (_schema_from_the_future, ["schema"]),
}


@pytest.mark.parametrize("name", READERS)
def test_missing_input(name, tmp, inputs):
    refused(name, tmp / "missing.h5", tmp / "o.h5", 3, ["no such file", "does not exist", "missing"])


@pytest.mark.parametrize("kind", sorted(BROKEN))
@pytest.mark.parametrize("name", READERS)
def test_broken_file(name, kind, tmp, inputs):
    make, needles = BROKEN[kind]
    src = inputs.loose(2)
    bad = tmp / f"{kind}.h5"
    make(src, bad)
    refused(name, bad, tmp / "o.h5", 3, needles)


# ---------------------------------------------------------------- hand-edited states ----------

def _pos(f):
    return f[T + "position/value"][()]


def nan_position(f):
    v = _pos(f)
    v[-1, 3, 0] = np.nan
    replace(f, T + "position/value", v)


def inf_position(f):
    v = _pos(f)
    v[-1, 0, 1] = np.inf
    replace(f, T + "position/value", v)


def negative_radius(f):
    r = f[T + "radius"][()]
    r[2] = -1.0
    replace(f, T + "radius", r)


def zero_radius(f):
    r = f[T + "radius"][()]
    r[0] = 0.0
    replace(f, T + "radius", r)


def nan_radius(f):
    r = f[T + "radius"][()]
    r[1] = np.nan
    replace(f, T + "radius", r)


def singular_cell(f):
    e = f[T + "box/edges/value"][()]
    e[-1, 1, :] = e[-1, 0, :]  # two equal cell vectors
    replace(f, T + "box/edges/value", e)


def zero_cell(f):
    e = f[T + "box/edges/value"][()]
    e[-1] = 0.0
    replace(f, T + "box/edges/value", e)


def nan_cell(f):
    e = f[T + "box/edges/value"][()]
    e[-1, 0, 0] = np.nan
    replace(f, T + "box/edges/value", e)


def deep_overlap(f):
    v = _pos(f)
    v[-1, 1] = v[-1, 0] + 0.5  # centres 0.5*sqrt(d) apart, radii 1: overlap > 1 radius
    replace(f, T + "position/value", v)


def coincident(f):
    v = _pos(f)
    v[-1, 1] = v[-1, 0]
    replace(f, T + "position/value", v)


def radius_count(f):
    replace(f, T + "radius", f[T + "radius"][()][:-1])


def position_rank(f):
    v = _pos(f)
    replace(f, T + "position/value", v[-1])  # [N][D] instead of [T][N][D]


def position_strings(f):
    n = _pos(f).shape[1]
    replace(f, T + "position/value", np.array([[b"x"] * n]))


def dimension_attr(f):
    f[T + "box"].attrs.modify("dimension", 3)  # edges and positions stay 2D


def dimension_4(f):
    f[T + "box"].attrs.modify("dimension", 4)


STATE_EDITS = {
    "nan-position": (nan_position, ["not finite", "nan"]),
    "inf-position": (inf_position, ["not finite", "inf"]),
    "negative-radius": (negative_radius, ["radius"]),
    "zero-radius": (zero_radius, ["radius"]),
    "nan-radius": (nan_radius, ["radius"]),
    "singular-cell": (singular_cell, ["cell", "singular"]),
    "zero-cell": (zero_cell, ["cell", "singular"]),
    "nan-cell": (nan_cell, ["cell", "finite"]),
    "deep-overlap": (deep_overlap, ["overlap"]),
    "coincident": (coincident, ["overlap", "coincid"]),
    "radius-count": (radius_count, ["radius", "shape", "particles"]),
    "position-rank": (position_rank, ["position", "shape", "rank"]),
    "position-strings": (position_strings, ["position", "type", "shape"]),
    "dimension-attr": (dimension_attr, ["dimension", "shape"]),
    "dimension-4": (dimension_4, ["dimension"]),
}


# Known findings still open (docs/robustness.md), as strict xfails. (rdf skipping the overlap
# check was one; fixed: it now validates its inputs like every reader.)
KNOWN = {}


def _known(name, edit):
    reason = KNOWN.get((name, edit))
    marks = [pytest.mark.xfail(strict=True, reason=reason)] if reason else []
    return pytest.param(name, edit, marks=marks, id=f"{name}-{edit}")


@pytest.mark.parametrize("name, edit", [_known(n, e) for n in READERS for e in sorted(STATE_EDITS)])
def test_hand_edited_state(name, edit, tmp, inputs):
    fn, needles = STATE_EDITS[edit]
    bad = copy_edit(inputs.loose(2), tmp / f"{edit}.h5", fn)
    refused(name, bad, tmp / "o.h5", 3, needles)


# Edits of the contact list need a state that has contacts: the compacted packing.

def contact_out_of_range(f):
    j = f[C + "j"][()]
    j[0] = f[T + "radius"].shape[0] + 5
    replace(f, C + "j", j)


def contact_negative_index(f):
    i = f[C + "i"][()]
    i[0] = -1
    replace(f, C + "i", i)


def negative_normal_force(f):
    fn = f[C + "normal_force"][()]
    fn[0] = -1e-3
    replace(f, C + "normal_force", fn)


def nan_normal_force(f):
    fn = f[C + "normal_force"][()]
    fn[-1] = np.nan
    replace(f, C + "normal_force", fn)


def nan_tangential_force(f):
    ft = f[C + "tangential_force"][()]
    ft[0, 0] = np.nan
    replace(f, C + "tangential_force", ft)


def offset_beyond(f):
    off = f[C + "offset"][()]
    off[-1] += 7
    replace(f, C + "offset", off)


def offset_decreasing(f):
    off = f[C + "offset"][()]
    off[-1] = 0 if off[-1] > 1 else off[-1]
    off[0] = 3
    replace(f, C + "offset", off)


def contact_column_length(f):
    replace(f, C + "normal_force", f[C + "normal_force"][()][:-1])


CONTACT_EDITS = {
    "contact-out-of-range": (contact_out_of_range, ["out of range"]),
    "contact-negative-index": (contact_negative_index, ["out of range", "negative"]),
    "negative-normal-force": (negative_normal_force, ["tensile", "normal force", "negative"]),
    "nan-normal-force": (nan_normal_force, ["finite", "nan"]),
    "nan-tangential-force": (nan_tangential_force, ["finite", "nan"]),
    "offset-beyond": (offset_beyond, ["offset", "contact"]),
    "offset-decreasing": (offset_decreasing, ["offset", "contact"]),
    "contact-column-length": (contact_column_length, ["contact", "length", "shape", "normal_force"]),
}


@pytest.mark.parametrize("edit", sorted(CONTACT_EDITS))
@pytest.mark.parametrize("name", READERS)
def test_hand_edited_contacts(name, edit, tmp, inputs):
    fn, needles = CONTACT_EDITS[edit]
    src = inputs.dense(2)
    bad = copy_edit(src, tmp / f"{edit}.h5", fn)
    extra = []
    if name == "compact":  # the dense packing is already at 0.80: ask for a little more
        extra = ["--phi", 0.81]
    refused(name, bad, tmp / "o.h5", 3, needles, extra)


# ---------------------------------------------------------------- wrong kind / dimension ------

def test_rdf_table_is_not_a_state(tmp, inputs):
    rdf = inputs.rdf_file()
    for name in READERS:
        extra = ["--phi", 0.85] if name == "compact" else []
        refused(name, rdf, tmp / f"o-{name}.h5", 3, ["particle", "kind", "rdf", "frames", "state"], extra)


def test_rdf_refuses_mixed_dimensions(tmp, inputs):
    a, b = inputs.loose(2), inputs.loose(3)
    fp = {a: fingerprint(a), b: fingerprint(b)}
    p = run("rdf", a, b, "--rmax", 1.5, "--out", tmp / "o.h5", check=False)
    assert_refused(p, "rdf", 3, ["dimension", "2D", "3D"], tmp / "o.h5", fp)


def test_deform_of_a_loose_packing_is_refused(tmp, inputs):
    # covered for 2D in tests/tools/test_deform.py; here in 3D and with the option order reversed
    refused("deform", inputs.loose(3), tmp / "o.h5", 3, ["jammed", "pressure"])


def test_compact_of_a_run_file_uses_or_refuses_clearly(tmp, inputs):
    """A deform run given to compact: either refused as the wrong kind (exit 3) or compacted from its
    last frame; never a crash."""
    rf = inputs.run_file(2)
    fp = fingerprint(rf)
    p = run("compact", rf, "--phi", 0.82, "--log-level", "warn", "--out", tmp / "o.h5", check=False)
    # 2: the run's last frame is already denser than the target (the 40 monodisperse disks
    # crystallise in deform's hydrostatic consolidation: phi 0.832 -> 0.905, docs/robustness.md)
    assert p.returncode in (0, 1, 2, 3), p.stderr
    assert fingerprint(rf) == fp
    if p.returncode:
        assert_refused(p, "compact", p.returncode, ["compact:"], tmp / "o.h5")


# ---------------------------------------------------------------- options ---------------------

OPTIONS = {
    "pack": [
        (["--n", "10", "--phi", "nan"], "--phi"),
        (["--n", "10", "--phi", "inf"], "--phi"),
        (["--n", "10", "--phi", "-0.2"], "--phi"),
        (["--n", "-5", "--phi", "0.3"], "--n"),
        (["--dim", "1", "--n", "10", "--phi", "0.3"], "--dim"),
        (["--n", "10", "--phi", "0.3", "--shuffles", "-1"], "--shuffles"),
        (["--n", "10", "--phi", "0.3", "--trials", "0"], "--trials"),
        (["--radii", "1:0", "--phi", "0.3"], "--radii"),
        (["--radii", "nan:4", "--phi", "0.3"], ["--radii", "radius"]),
        (["--phi", "0.3"], ["--n", "--radii"]),
        (["--n", "10", "--radii", "1:5", "--phi", "0.3"], ["--n", "--radii"]),
        (["--n", "10", "--phi", "0.3", "--log-level", "loud"], "--log-level"),
    ],
    "shuffle": [
        (["--shuffles", "-1"], "--shuffles"),
        (["--autocorrelation"], "--autocorrelation"),  # with an input: contradictory
    ],
    "compact": [
        (["--phi", "0.3"], ["--phi", "current", "below"]),        # target <= current (0.5)
        (["--phi", "0.5"], ["--phi", "current", "below"]),
        (["--phi", "1.2"], "--phi"),
        (["--phi", "nan"], "--phi"),
        (["--phi", "0.84", "--pressure", "-4e-5"], "--pressure"),
        (["--phi", "0.84", "--pressure", "0"], "--pressure"),
        (["--phi", "0.84", "--pressure", "nan"], "--pressure"),
        (["--phi", "0.84", "--pressure", "inf"], "--pressure"),
        (["--phi", "0.84", "--mu", "-0.1"], "--mu"),
        (["--phi", "0.84", "--tolerance", "0"], "--tolerance"),
        (["--phi", "0.84", "--solver", "magic"], "--solver"),
    ],
    "deform": [
        (["--pressure", "-6e-5"], "--pressure"),
        (["--pressure", "0"], "--pressure"),
        (["--mu", "-0.1"], "--mu"),
        (["--mu", "nan"], "--mu"),
        (["--lambda", "-0.1"], "--lambda"),
        (["--lambda", "1.5"], "--lambda"),
        (["--increment", "0"], "--increment"),
        (["--increment", "-1e-3"], "--increment"),
        (["--increment", "nan"], "--increment"),
        (["--strain", "0"], "--strain"),
        (["--snapshot-every", "0"], "--snapshot-every"),
        (["--snapshot-every", "-3"], "--snapshot-every"),
        (["--tolerance", "0"], "--tolerance"),
        (["--tolerance", "-1e-6"], "--tolerance"),
        (["--stress-tolerance", "0"], "--stress-tolerance"),
        (["--stress-tolerance", "1.5"], "--stress-tolerance"),
        (["--stress-tolerance", "nan"], "--stress-tolerance"),
        (["--predictor", "-0.1"], "--predictor"),
        (["--predictor", "1.5"], "--predictor"),
        (["--predictor", "nan"], "--predictor"),
        (["--mode", "pure-shear"], "--mode"),
        (["--solver", "magic"], "--solver"),
        (["--equilibrate", "dynamics"], "--equilibrate"),
    ],
    "conduct": [
        (["--resistance", "-1"], "--resistance"),
        (["--resistance", "0"], "--resistance"),
        (["--resistance", "nan"], "--resistance"),
        (["--radius-m", "0"], "--radius-m"),
        (["--pressure-pa", "-1e5"], "--pressure-pa"),
        (["--nondim-pressure", "-4e-5"], "--nondim-pressure"),
        (["--law", "hertz", "--poisson", "0.6"], "--poisson"),
        (["--law", "hertz", "--youngs-modulus", "0"], "--youngs-modulus"),
        (["--law", "hertz", "--particle-conductivity", "-1"], "--particle-conductivity"),
        (["--bulk-resistance", "-1"], "--bulk-resistance"),
        (["--thickness", "0"], "--thickness"),
        (["--tolerance", "0"], "--tolerance"),
        (["--law", "ohm"], "--law"),
        (["--solver", "magic"], "--solver"),
    ],
    "rdf": [
        (["--rmax", "0"], "--rmax"),
        (["--rmax", "-1"], "--rmax"),
        (["--rmax", "nan"], "--rmax"),
        (["--rmax", "100"], "--rmax"),  # beyond half the smallest plane distance
        (["--bins", "0"], "--bins"),
        (["--bins", "-4"], "--bins"),
        (["--snapshot", "often"], "--snapshot"),
    ],
}


def _option_cases():
    for name, cases in OPTIONS.items():
        for case in cases:
            marks = ()
            if hasattr(case, "values"):  # a pytest.param carrying an xfail mark
                marks, case = case.marks, case.values
            args, needle = case
            yield pytest.param(name, args, needle, id=f"{name}:{' '.join(args)}", marks=marks)


@pytest.mark.parametrize("name, args, needle", list(_option_cases()))
def test_bad_option(name, args, needle, tmp, inputs):
    out = tmp / "o.h5"
    if name == "pack":
        p = run("pack", *args, "--out", out, check=False)
        assert_refused(p, name, 2, needle, out)
        return
    inp = {"deform": inputs.dense, "conduct": inputs.dense}.get(name, inputs.loose)(2)
    fp = {inp: fingerprint(inp)}
    if name == "rdf":
        cmd = [inp, "--rmax", "1.5", *args]
    elif name == "compact":
        cmd = [inp, "--log-level", "warn", *args]
    else:
        cmd = [*base_args(name, inp), *args]
    p = run(name, *cmd, "--out", out, check=False)
    assert_refused(p, name, 2, needle, out, fp)


def test_conduct_missing_and_bad_table(tmp, inputs):
    inp = inputs.dense(2)
    fp = {inp: fingerprint(inp)}
    p = run("conduct", inp, "--law", f"table:{tmp / 'none.csv'}", "--out", tmp / "o.h5", check=False)
    assert_refused(p, "conduct", 3, ["none.csv", "table"], tmp / "o.h5", fp)
    for text in ["load,resistance\n", "load,resistance\n1,abc\n", "load,resistance\n2,1\n1,-1\n",
                 "load,resistance\nnan,1\n2,1\n"]:
        (tmp / "bad.csv").write_text(text)
        p = run("conduct", inp, "--law", f"table:{tmp / 'bad.csv'}", "--out", tmp / "o.h5", check=False)
        assert_refused(p, "conduct", 3, ["bad.csv", "table"], tmp / "o.h5", fp)


def test_rdf_snapshot_out_of_range(tmp, inputs):
    inp = inputs.loose(2)
    p = run("rdf", inp, "--rmax", 1.5, "--snapshot", 7, "--out", tmp / "o.h5", check=False)
    assert_refused(p, "rdf", 3, ["frame", "snapshot", "range"], tmp / "o.h5", {inp: fingerprint(inp)})


@pytest.mark.parametrize("name", READERS)
def test_output_is_the_input(name, tmp, inputs):
    """--out naming the input itself, even with --force: the input must survive (refused, or
    replaced atomically by a complete file only after reading; never truncated)."""
    src = inputs.dense(2) if name in ("deform", "conduct") else inputs.loose(2)
    inp = tmp / "in.h5"
    shutil.copyfile(src, inp)
    fp = fingerprint(inp)
    extra = ["--phi", 0.84] if name == "compact" else []
    p = run(name, *base_args(name, inp), *extra, "--out", inp, "--force", check=False)
    assert p.returncode != 70 and "internal" not in p.stderr.lower(), p.stderr
    if p.returncode == 0:
        # replaced: must be a complete file of ours; recorded as a finding in docs/robustness.md
        with h5py.File(inp) as f:
            assert int(f.attrs["complete"]) == 1
    else:
        assert fingerprint(inp) == fp
        assert len(p.stderr.strip().splitlines()) == 1
