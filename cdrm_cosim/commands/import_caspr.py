"""Convert a single-link CASPR model (its bodies XML and cables XML, from CASPR's
data/model_config/models) into a generic CDPR robot file (``[robot] model = "cdpr"``),
naming its source; the file is loaded and checked by the cdpr family before it is written.
The mapping and the defaults for what CASPR lacks are in docs/families/cdpr.md, section 8."""

from __future__ import annotations

import argparse
import os
import shlex
from pathlib import Path

from cdrm_cosim.loading.caspr_import import import_caspr
from cdrm_cosim.errors import UsageError
from plant_models.datafiles import valid_name

NAME = "import-caspr"
HELP = "convert a CASPR model (bodies XML, cables XML) into a generic CDPR robot file"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("bodies", type=Path, metavar="BODIES.xml", help="CASPR bodies file (<bodies_system>, one link)")
    parser.add_argument("cables", type=Path, metavar="CABLES.xml", help="CASPR cables file (<cables>)")
    parser.add_argument("--out", type=Path, required=True, metavar="ROBOT.toml", help="the robot file to write")
    parser.add_argument("--cable-set", metavar="NAME", help="the cable set (default: the file's default_cable_set)")
    parser.add_argument("--name", help="the robot's name (default: the bodies file's name without _bodies, lower case)")
    parser.add_argument("--source", default="", metavar="TEXT",
                        help="where the XML files come from (repository, commit), written into the file")
    parser.add_argument("--force", action="store_true", help="replace an existing ROBOT.toml")


def run(args: argparse.Namespace) -> int:
    if args.name is not None and valid_name(args.name):
        raise UsageError(f"--name: {valid_name(args.name)}")
    if args.out.suffix != ".toml":
        raise UsageError(f"--out: a robot file ends in .toml, got {str(args.out)!r}")
    if args.out.exists() and not args.force:
        raise UsageError(f"--out: {args.out} exists (--force replaces it)")
    command = ["cdrm-cosim", NAME, str(args.bodies), str(args.cables)]
    if args.cable_set is not None:
        command += ["--cable-set", args.cable_set]
    if args.name is not None:
        command += ["--name", args.name]
    if args.source:
        command += ["--source", args.source]
    header = ["Converted from a CASPR model (https://github.com/darwinlau/CASPR, Lau et al.) by cdrm-cosim import-caspr;",
              "only its numbers are used.",
              f"Bodies: {args.bodies}", f"Cables: {args.cables}"]
    if args.source:
        header.append(f"Source: {args.source}")
    header.append("Command: " + " ".join(shlex.quote(word) for word in command + ["--out", str(args.out)]))
    result = import_caspr(args.bodies, args.cables, name=args.name, cable_set=args.cable_set, source=args.source,
                          header=header)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    partial = args.out.with_name(f".{args.out.name}.partial")
    partial.write_text(result.text, encoding="utf-8")
    os.replace(partial, args.out)
    c = result.converted
    kind = "suspended" if c.suspended else "fully constrained"
    print(f"wrote {args.out}: {c.name}, {len(c.cables)} cables, {c.motion}{' ' + c.plane if c.plane else ''}, {kind}, "
          f"cable set {c.cable_set!r}, "
          f"internal_step {c.internal_step:g} s")
    for note in c.notes:
        print(f"  note: {note}")
    return 0
