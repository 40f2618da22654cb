# Render step: XDMF sidecars for ParaView, PNG pictures, and the 2D shear animation (docs/visualization.md).
# Self-contained: include it from the Snakefile (`include: "workflow/rules/render.smk"`) and ask
# for `render_all` (or single files).  Python is snakemake's own interpreter (sys.executable, i.e.
# Debian's /usr/bin/python3) running analysis/granular_viz; tools from GRANULAR_BIN / bin_dir.
#
# Config keys (all under `render:`, every one optional; defaults in RENDER_DEFAULTS below):
#   out_dir      where everything goes (default: <results_dir>/<profile>/render)
#   files        {name: path} or {name: {path: P, views: [...], frames: [...]}}: files to picture.
#                path is relative to the working directory (or absolute).
#   views        default views of a file: packing, forces, current (2D; current needs conduct
#                output), forces3d (3D).  A 2D view asked of a 3D file (or vice versa) fails.
#   frames       default frames (indices, negative from the end), e.g. [0, -1]
#   size         picture size in pixels, "WIDTHxHEIGHT"
#   dpi          matplotlib dots per inch (fonts scale with it)
#   engine3d     forces3d through "matplotlib" or "paraview" (pvpython under xvfb-run;
#                scripts/install-viz-deps.sh installs it)
#   xdmf         true: render_all also writes an XDMF sidecar (.xmf + .xmf.h5) for every file
#   from_plan    true: also picture the workflow's picture study (PLAN.picture_loose/dense/network,
#                when the Snakefile defines PLAN): loose and dense as packing+forces, the
#                conductivity network as current
#   animate      {name: path} of 2D runs to animate (GIF; name.mp4 targets need ffmpeg)
#   fps, every   animation frame rate, and use every k-th frame of the run
#   anim_size    animation size "WIDTHxHEIGHT"
#   shear2d      a 2D simple-shear run made here for the animation (pack -> compact -> deform):
#                {enabled, n, phi_loose, phi_dense, pressure, strain, increment, mu,
#                 snapshot_every, seed, prep_mu}; with enabled: true it is animated as "shear2d".
#                prep_mu null: frictionless compaction to phi_dense (jammed only above ~0.84);
#                a number: compaction to jamming at the pressure with that friction (no --phi).
# The project's config/schema.yaml must allow the `render` key (top level is closed); a schema:
#   render: {type: object}   (the keys above are checked here, at parse time)
include: "render_common.smk"


rule render_all:
    """All pictures, XDMF sidecars and animations of the render config."""
    input:
        render_targets(),


rule render_xdmf:
    """XDMF 2 sidecar (ParaView's legacy XDMF reader) of one state/run/conductivity file."""
    input:
        _render_input,
    output:
        xmf=f"{RENDER_DIR}/{{name}}.xmf",
        data=f"{RENDER_DIR}/{{name}}.xmf.h5",
    log:
        f"{RENDER_DIR}/logs/{{name}}.xdmf.log",
    wildcard_constraints:
        name=r"[A-Za-z0-9_.-][A-Za-z0-9_.-]*",
    params:
        py=RENDER_PY,
        pypath=RENDER_PYPATH,
    shell:
        "PYTHONPATH={params.pypath} {params.py} -m granular_viz xdmf {input} --out {output.xmf} > {log} 2>&1"


rule render_picture:
    """One PNG: file {name}, view {view}, frame {frame}."""
    input:
        _render_input,
    output:
        f"{RENDER_DIR}/{{name}}.{{view}}.f{{frame}}.png",
    log:
        f"{RENDER_DIR}/logs/{{name}}.{{view}}.f{{frame}}.log",
    wildcard_constraints:
        name=r"[A-Za-z0-9_-][A-Za-z0-9_-]*",
        view="|".join(_VIEWS),
        frame=r"-?\d\d*",
    params:
        py=RENDER_PY,
        pypath=RENDER_PYPATH,
        size=RENDER["size"],
        dpi=RENDER["dpi"],
        engine=lambda w: RENDER["engine3d"] if w.view == "forces3d" else "matplotlib",
    shell:
        "PYTHONPATH={params.pypath} {params.py} -m granular_viz render {input} --frame {wildcards.frame}"
        " --view {wildcards.view} --engine {params.engine} --size {params.size} --dpi {params.dpi}"
        " --out {output} > {log} 2>&1"


rule render_animation:
    """Force chains over a 2D run's frames: GIF (Pillow) or MP4 (ffmpeg)."""
    input:
        _animation_input,
    output:
        f"{RENDER_DIR}/{{name}}.{{ext}}",
    log:
        f"{RENDER_DIR}/logs/{{name}}.{{ext}}.log",
    wildcard_constraints:
        name=r"[A-Za-z0-9_-][A-Za-z0-9_-]*",
        ext="gif|mp4",
    params:
        py=RENDER_PY,
        pypath=RENDER_PYPATH,
        fps=RENDER["fps"],
        every=RENDER["every"],
        size=RENDER["anim_size"],
    shell:
        "PYTHONPATH={params.pypath} {params.py} -m granular_viz animate {input} --out {output}"
        " --fps {params.fps} --every {params.every} --size {params.size} > {log} 2>&1"


# ---- the 2D simple-shear run behind the animation (one rule per tool call) ----
rule render_shear2d_pack:
    output:
        f"{RENDER_SHEAR}/loose.h5",
    log:
        f"{RENDER_DIR}/logs/shear2d.pack.log",
    params:
        bin=RENDER_BIN,
        n=RENDER["shear2d"]["n"],
        phi=RENDER["shear2d"]["phi_loose"],
        seed=RENDER["shear2d"]["seed"],
    shell:
        "{params.bin}/pack --dim 2 --n {params.n} --phi {params.phi} --seed {params.seed} --out {output} > {log} 2>&1"


rule render_shear2d_compact:
    input:
        f"{RENDER_SHEAR}/loose.h5",
    output:
        f"{RENDER_SHEAR}/dense.h5",
    log:
        f"{RENDER_DIR}/logs/shear2d.compact.log",
    params:
        bin=RENDER_BIN,
        pressure=RENDER["shear2d"]["pressure"],
        how=(f"--phi {RENDER['shear2d']['phi_dense']} --mu 0" if RENDER["shear2d"]["prep_mu"] is None
             else f"--mu {RENDER['shear2d']['prep_mu']}"),
    shell:
        "{params.bin}/compact {input} {params.how} --pressure {params.pressure} --threads 1 --out {output} > {log} 2>&1"


rule render_shear2d_deform:
    input:
        f"{RENDER_SHEAR}/dense.h5",
    output:
        f"{RENDER_SHEAR}/run.h5",
    log:
        f"{RENDER_DIR}/logs/shear2d.deform.log",
    params:
        bin=RENDER_BIN,
        strain=RENDER["shear2d"]["strain"],
        increment=RENDER["shear2d"]["increment"],
        mu=RENDER["shear2d"]["mu"],
        pressure=RENDER["shear2d"]["pressure"],
        every=RENDER["shear2d"]["snapshot_every"],
    shell:
        # exit 1 with a complete file: the run stopped early (engine limitation); animate what it reached
        "rc=0; {params.bin}/deform {input} --mode simple-shear --strain {params.strain} --increment {params.increment}"
        " --mu {params.mu} --pressure {params.pressure} --snapshot-every {params.every} --threads 1 --out {output} > {log} 2>&1 || rc=$?;"
        " if [ $rc -eq 1 ] && [ -s {output} ]; then echo 'workflow: deform exit 1 (stopped early), run file kept' >> {log};"
        " elif [ $rc -ne 0 ]; then exit $rc; fi"
