# Configuration and helper functions of the render step (rules in render.smk, which includes this).
import os
import sys

RENDER_DEFAULTS = {
    "out_dir": None,
    "files": {},
    "views": ["packing", "forces"],
    "frames": [-1],
    "size": "1000x1000",
    "dpi": 100,
    "engine3d": "matplotlib",
    "xdmf": True,
    "from_plan": False,
    "animate": {},
    "fps": 6,
    "every": 1,
    "anim_size": "800x900",
    "shear2d": {"enabled": False, "n": 132, "phi_loose": 0.43, "phi_dense": 0.80, "pressure": 6.0e-5,
                "strain": 0.05, "increment": 1.0e-3, "mu": 0.3, "snapshot_every": 2, "seed": 1,
                "prep_mu": None},
}
RENDER = {**RENDER_DEFAULTS, **(config.get("render") or {})}
RENDER["shear2d"] = {**RENDER_DEFAULTS["shear2d"], **(RENDER["shear2d"] or {})}
_unknown = set(RENDER) - set(RENDER_DEFAULTS)
if _unknown:
    raise ValueError(f"render: unknown config keys {sorted(_unknown)} (known: {sorted(RENDER_DEFAULTS)})")
_VIEWS = ("packing", "forces", "current", "forces3d")
# <results_dir>/<profile>/render as the rest of the workflow's outputs (PLAN.root); included on its
# own, without a profile in the config, <results_dir>/render
RENDER_DIR = RENDER["out_dir"] or os.path.join(os.path.normpath(config.get("results_dir", "results")),
                                               *([config["profile"]] if config.get("profile") else []), "render")
RENDER_PY = sys.executable
# analysis/ next to this file's workflow/rules/ (independent of which Snakefile includes it)
RENDER_PYPATH = os.path.abspath(os.path.join(str(workflow.current_basedir), "..", "..", "analysis"))
RENDER_BIN = os.path.abspath(os.environ.get("GRANULAR_BIN", config.get("bin_dir", "build/bin")))
RENDER_SHEAR = os.path.join(RENDER_DIR, "shear2d")


def _render_entries():
    """{name: {"path", "views", "frames"}} of every file to picture."""
    out = {}
    for name, v in (RENDER["files"] or {}).items():
        v = {"path": v} if isinstance(v, str) else dict(v)
        v.setdefault("views", RENDER["views"])
        v.setdefault("frames", RENDER["frames"])
        bad = set(v["views"]) - set(_VIEWS)
        if bad:
            raise ValueError(f"render.files.{name}: unknown views {sorted(bad)} (known: {_VIEWS})")
        out[name] = v
    if RENDER["from_plan"] and "PLAN" in globals():
        out.setdefault("pictures_loose", {"path": PLAN.picture_loose(), "views": ["packing"], "frames": [-1]})
        out.setdefault("pictures_dense", {"path": PLAN.picture_dense(), "views": ["packing", "forces"], "frames": [-1]})
        out.setdefault("pictures_network", {"path": PLAN.picture_network(), "views": ["current"], "frames": [-1]})
    if RENDER["shear2d"]["enabled"]:
        out.setdefault("shear2d", {"path": f"{RENDER_SHEAR}/run.h5", "views": ["packing", "forces"], "frames": [0, -1]})
    return out


def _render_animations():
    out = dict(RENDER["animate"] or {})
    if RENDER["shear2d"]["enabled"]:
        out.setdefault("shear2d", f"{RENDER_SHEAR}/run.h5")
    return out


def _render_input(w):
    e = _render_entries()
    if w.name not in e:
        raise ValueError(f"render: no file named {w.name!r} (render.files has {sorted(e)})")
    return e[w.name]["path"]


def _animation_input(w):
    a = _render_animations()
    if w.name not in a:
        raise ValueError(f"render: no run named {w.name!r} to animate (render.animate has {sorted(a)})")
    return a[w.name]


def render_targets():
    """Every picture, sidecar and animation the render config asks for."""
    out = []
    for name, e in _render_entries().items():
        for view in e["views"]:
            for frame in e["frames"]:
                out.append(f"{RENDER_DIR}/{name}.{view}.f{frame}.png")
        if RENDER["xdmf"]:
            out.append(f"{RENDER_DIR}/{name}.xmf")
    out.extend(f"{RENDER_DIR}/{name}.gif" for name in _render_animations())
    return out


