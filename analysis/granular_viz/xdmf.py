"""XDMF 2 sidecars so ParaView opens any state, run or conductivity file as a time series.

`write_xdmf("run.h5")` writes `run.xmf` (the XML, opened in ParaView with the *legacy* XDMF reader,
"XDMF Reader", not Xdmf3) and `run.xmf.h5` (derived arrays that the state file does not hold).
Every frame of the file is one step of a temporal collection holding three grids:

particles  Polyvertex, N one-vertex cells at the centres.  Point data: radius, contact_count
           (contacts carrying f_n > 1e-12 k_n R), net_force (vector sum of contact forces, 3 components;
           about zero in equilibrium), rotation (accumulated; angle in 2D, vector in 3D) when the
           file has it, and every per-particle field of the file (e.g. potential).
           Positions, radius and the per-particle fields are read straight from the state file
           (absolute path, HDF5 hyperslab of frame t); nothing is copied.
contacts   Polyline line cells. Cell data: normal_force, tangential_force (magnitude), sliding
           (0/1), every extra per-contact field (e.g. current), contact (row of the contact in
           the frame: offset[t] + contact is its row in /connectivity/contacts), part.
           Periodic boundary: a contact inside the cell (shift = 0) is the segment x_i -> x_j;
           a contact across the boundary is split at its contact point into two spokes,
           x_i -> x_i + l r_i/(r_i+r_j) (part 1) and x_j -> x_j - l r_j/(r_i+r_j) (part 2), each
           lying inside its own particle, so no line ever spans the cell.  Cells therefore number
           M + (contacts across the boundary); filter on part == 0|1 to count contacts once.
cell       the periodic cell's edges as line cells (4 in 2D, 12 in 3D), following the deformation.

2D files use GeometryType XY (ParaView puts them in the z = 0 plane).  Time values are the
file's frame times when strictly increasing, else the steps, else the frame index (the chosen
source is recorded in an Information element "time_source").
"""
from __future__ import annotations

import os
import tempfile
from xml.sax.saxutils import escape, quoteattr

import h5py
import numpy as np

from granular_analysis import io

from . import network

SIDECAR_DATA_SUFFIX = ".h5"  # run.xmf -> run.xmf.h5


def sidecar_paths(state_path: str, out: str | None = None) -> tuple[str, str]:
    """(xmf path, companion data path) for a state file and an optional explicit .xmf path."""
    if out is None:
        base = os.path.splitext(os.path.abspath(state_path))[0]
        out = base + ".xmf"
    out = os.path.abspath(out)
    return out, out + SIDECAR_DATA_SUFFIX


def _time_values(sf: io.StateFile):
    for name, v in (("time", sf.times), ("step", sf.steps)):
        v = np.asarray(v, dtype=float)
        if len(v) == 1 or (len(v) > 1 and np.all(np.diff(v) > 0)):
            return name, v
    return "frame", np.arange(sf.n_frames, dtype=float)


def _numtype(dtype: np.dtype) -> tuple[str, int]:
    dtype = np.dtype(dtype)
    if dtype.kind == "f":
        return "Float", dtype.itemsize
    if dtype.kind == "u":
        return ("UChar", 1) if dtype.itemsize == 1 else ("UInt", dtype.itemsize)
    if dtype.kind == "i":
        return ("Char", 1) if dtype.itemsize == 1 else ("Int", dtype.itemsize)
    raise ValueError(f"no XDMF number type for {dtype}")


def _h5item(file: str, path: str, shape, dtype) -> str:
    nt, prec = _numtype(dtype)
    dims = " ".join(str(int(s)) for s in shape)
    return (f'<DataItem Dimensions="{dims}" NumberType="{nt}" Precision="{prec}" Format="HDF">'
            f'{escape(file)}:/{path.lstrip("/")}</DataItem>')


def _slab(file: str, path: str, full_shape, dtype, start0: int, count0: int, leading_frame: bool) -> str:
    """A hyperslab of rows [start0, start0+count0) of the first axis (dropping it when leading_frame
    selects one frame of a [T][...] dataset)."""
    full_shape = [int(s) for s in full_shape]
    nd = len(full_shape)
    start = [start0] + [0] * (nd - 1)
    stride = [1] * nd
    count = [count0] + full_shape[1:]
    out_shape = full_shape[1:] if leading_frame else count
    dims = " ".join(str(s) for s in out_shape)
    sel = " ".join(str(v) for v in start + stride + count)
    return (f'<DataItem ItemType="HyperSlab" Dimensions="{dims}" Type="HyperSlab">'
            f'<DataItem Dimensions="3 {nd}" Format="XML">{sel}</DataItem>'
            f'{_h5item(file, path, full_shape, dtype)}</DataItem>')


def _attr(name: str, center: str, item: str, kind: str = "Scalar") -> str:
    return f'<Attribute Name={quoteattr(name)} AttributeType="{kind}" Center="{center}">{item}</Attribute>'


def _pad3(a: np.ndarray) -> np.ndarray:
    if a.shape[-1] == 3:
        return a
    out = np.zeros(a.shape[:-1] + (3,))
    out[..., : a.shape[-1]] = a
    return out


def _atomic_write_text(path: str, text: str):
    d = os.path.dirname(path) or "."
    fd, tmp = tempfile.mkstemp(prefix="." + os.path.basename(path) + ".", dir=d)
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def write_xdmf(state_path: str, out: str | None = None, force: bool = False) -> str:
    """Write the sidecar (.xmf + .xmf.h5) for a state/run/conductivity file; return the .xmf path."""
    xmf, data = sidecar_paths(state_path, out)
    for p in (xmf, data):
        if os.path.exists(p) and not force:
            raise FileExistsError(f"{p}: exists (use --force to replace it)")
    src = os.path.abspath(state_path)
    with io.StateFile(src) as sf:
        D, N, T = sf.dim, sf.n_particles, sf.n_frames
        geom = "XY" if D == 2 else "XYZ"
        time_source, tvals = _time_values(sf)

        # ---- derived arrays, concatenated over frames like the state file's contacts ----
        counts = np.zeros((T, N))
        netf = np.zeros((T, N, 3))
        pts, segs, rows, parts, fn, ft, sl = [], [], [], [], [], [], []
        extra = {k: [] for k in sf.contact_field_names}
        p_off, c_off = [0], [0]
        cell_pts = np.zeros((T, 2 * (4 if D == 2 else 12), D))
        for t in range(T):
            fr = sf.frame(t)
            counts[t] = network.contact_count(fr)
            netf[t] = _pad3(network.net_force(fr))
            P, S, R, part = network.spoke_segments(fr)
            pts.append(P)
            segs.append(S)
            rows.append(R)
            parts.append(part)
            fn.append(fr.normal_force[R])
            ft.append(network.tangential_magnitude(fr)[R])
            sl.append(fr.sliding[R].astype(np.uint8))
            for k in extra:
                extra[k].append(fr.contact_fields[k][R])
            p_off.append(p_off[-1] + len(P))
            c_off.append(c_off[-1] + len(S))
            cell_pts[t] = network.cell_edges_segments(fr.edges).reshape(-1, D)
        cat = lambda xs, shape, dt: np.concatenate(xs).astype(dt) if xs else np.zeros(shape, dt)
        arrays = {
            "particles/vertex": np.arange(N, dtype=np.int64),
            "particles/contact_count": counts,
            "particles/net_force": netf,
            "contacts/points": cat(pts, (0, D), float).reshape(-1, D),
            "contacts/segments": cat(segs, (0, 2), np.int64).reshape(-1, 2),
            "contacts/contact": cat(rows, (0,), np.int64),
            "contacts/part": cat(parts, (0,), np.int8),
            "contacts/normal_force": cat(fn, (0,), float),
            "contacts/tangential_force": cat(ft, (0,), float),
            "contacts/sliding": cat(sl, (0,), np.uint8),
            "contacts/point_offset": np.array(p_off, dtype=np.int64),
            "contacts/cell_offset": np.array(c_off, dtype=np.int64),
            "cell/points": cell_pts,
            "cell/segments": np.arange(cell_pts.shape[1], dtype=np.int64).reshape(-1, 2),
        }
        for k, v in extra.items():
            arrays["contacts/" + k] = cat(v, (0,), float)
        tmp = data + ".tmp.%d" % os.getpid()
        try:
            with h5py.File(tmp, "w") as h:
                h.attrs["source"] = src
                h.attrs["written_by"] = "granular_viz.xdmf"
                for k, v in arrays.items():
                    h[k] = v
            os.replace(tmp, data)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        shapes = {k: v.shape for k, v in arrays.items()}
        dtypes = {k: v.dtype for k, v in arrays.items()}

        def dslab(name, start, count, leading_frame=False):
            return _slab(data, name, shapes[name], dtypes[name], start, count, leading_frame)

        def sslab(path, start, count, leading_frame=False):
            ds = sf.h5[path]
            return _slab(src, path, ds.shape, ds.dtype, start, count, leading_frame)

        out = ['<?xml version="1.0" ?>', '<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>', '<Xdmf Version="2.0">',
               "<Domain>",
               f'<Information Name="source" Value={quoteattr(src)}/>',
               f'<Information Name="time_source" Value="{time_source}"/>',
               '<Information Name="periodic_contacts" Value="contacts across the boundary are split at '
               'the contact point into two spokes (part 1: from i, part 2: from j)"/>',
               f'<Grid Name={quoteattr(os.path.basename(src))} GridType="Collection" CollectionType="Temporal">']
        radius_item = _h5item(src, io.RADIUS, sf.h5[io.RADIUS].shape, sf.h5[io.RADIUS].dtype)
        for t in range(T):
            out.append(f'<Grid Name="frame_{t}" GridType="Collection" CollectionType="Spatial">')
            out.append(f'<Time Value="{tvals[t]!r}"/>')
            # particles
            out.append('<Grid Name="particles" GridType="Uniform">')
            # Topologies are always hyperslabs: the legacy reader then skips its geometry cache
            # (keyed on the DataItem text, which would be wrong across frames) without complaining.
            out.append(f'<Topology TopologyType="Polyvertex" NumberOfElements="{N}" NodesPerElement="1">'
                       f'{dslab("particles/vertex", 0, N)}</Topology>')
            out.append(f'<Geometry GeometryType="{geom}">{sslab(io.POSITION_VALUE, t, 1, True)}</Geometry>')
            out.append(_attr("radius", "Node", radius_item))
            out.append(_attr("contact_count", "Node", dslab("particles/contact_count", t, 1, True)))
            out.append(_attr("net_force", "Node", dslab("particles/net_force", t, 1, True), "Vector"))
            if sf.has_rotation:  # accumulated rotation: angle (2D) or rotation vector (3D)
                out.append(_attr("rotation", "Node", sslab(io.ROTATION_VALUE, t, 1, True),
                                 "Scalar" if D == 2 else "Vector"))
            for k in sf.particle_field_names:
                out.append(_attr(k, "Node", sslab(io.particle_field_path(k), t, 1, True)))
            out.append("</Grid>")
            # contacts (omitted in frames without any: an empty grid is not valid XDMF)
            pb, pe = p_off[t], p_off[t + 1]
            cb, ce = c_off[t], c_off[t + 1]
            if ce > cb:
                out.append('<Grid Name="contacts" GridType="Uniform">')
                out.append(f'<Topology TopologyType="Polyline" NumberOfElements="{ce - cb}" NodesPerElement="2">'
                           f'{dslab("contacts/segments", cb, ce - cb)}</Topology>')
                out.append(f'<Geometry GeometryType="{geom}">{dslab("contacts/points", pb, pe - pb)}</Geometry>')
                for k in ["normal_force", "tangential_force", "sliding", *sf.contact_field_names, "contact", "part"]:
                    out.append(_attr(k, "Cell", dslab("contacts/" + k, cb, ce - cb)))
                out.append("</Grid>")
            # cell outline
            K = shapes["cell/segments"][0]
            out.append('<Grid Name="cell" GridType="Uniform">')
            out.append(f'<Topology TopologyType="Polyline" NumberOfElements="{K}" NodesPerElement="2">'
                       f'{dslab("cell/segments", 0, K)}</Topology>')
            out.append(f'<Geometry GeometryType="{geom}">{dslab("cell/points", t, 1, True)}</Geometry>')
            out.append("</Grid>")
            out.append("</Grid>")
        out += ["</Grid>", "</Domain>", "</Xdmf>", ""]
    _atomic_write_text(xmf, "\n".join(out))
    return xmf
