"""Seeing the packings: XDMF sidecars for ParaView, matplotlib pictures and animations.

Files are read through the analysis loader, granular_analysis.io (its StateFile reads one frame
at a time; it is the only place that names HDF5 datasets). Modules: network (periodic contact
geometry), xdmf (sidecar writer), render (PNG pictures), animate (GIF/MP4 of a run), pvrender (3D
render through pvpython when ParaView is installed).  CLI: /usr/bin/python3 -m granular_viz --help
"""
__version__ = "0.1.0"
