"""Shared start of every workflow script: import path, log redirection, provenance attrs."""
import json
import logging
import os
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "analysis"))


def start(snakemake):
    """Send stderr and logging to the rule's log; return a logger."""
    if snakemake.log:
        fh = open(snakemake.log[0], "w")
        sys.stderr = fh
        logging.basicConfig(stream=fh, level=logging.INFO, format="%(asctime)s %(message)s")
    return logging.getLogger(os.path.basename(snakemake.rule if hasattr(snakemake, "rule") else "script"))


def tool_versions(datasets):
    """{tool: version (git describe)} over loaded files, for the NetCDF attrs."""
    out = {}
    for ds in datasets:
        tool = ds.attrs.get("provenance_tool")
        if tool:
            out[tool] = f"{ds.attrs.get('provenance_version', '?')} ({ds.attrs.get('provenance_git_describe', '?')})"
    return json.dumps(out, sort_keys=True)
