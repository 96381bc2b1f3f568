"""Inspect and convert occupancy grid maps: `botlab map info MAP`, `botlab map convert IN OUT`.

Formats by extension: .map (botlab text), .png (grey, y up), .pgm + .yaml (ROS
map_server pair; .yaml names the pair). An image with a ROS .yaml of the same name
takes its resolution and origin from it; otherwise give --meters-per-cell/--origin.
A malformed file gets a message naming the line and exit code 2.
"""

from __future__ import annotations

import argparse

from botlab.argtypes import finite_float, positive_float


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="map_command", metavar="<subcommand>", required=True)
    info = sub.add_parser("info", help="size, resolution, origin and cell counts of a map",
                          description="Size, resolution, origin, extent and occupied/free/unknown counts.")
    info.add_argument("map", help="a .map, .yaml, .pgm or .png file")
    _geometry_flags(info)
    convert = sub.add_parser("convert", help="convert between .map, .png and .pgm/.yaml",
                             description="Convert a map; formats from the extensions "
                                         "(.map, .png, .pgm (+.yaml), .yaml).")
    convert.add_argument("input", help="a .map, .yaml, .pgm or .png file")
    convert.add_argument("output", help="a .map, .png, .pgm or .yaml file to write")
    convert.add_argument("--force", action="store_true",
                         help="overwrite the companion file of a .pgm/.yaml pair when it already exists")
    _geometry_flags(convert)


def _geometry_flags(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--meters-per-cell", type=positive_float, default=None,
                        help="cell size of a bare image input (default 0.05)")
    parser.add_argument("--origin", type=finite_float, nargs=2, metavar=("X", "Y"), default=None,
                        help="world position of the lower-left corner of a bare image input (default: centred)")


def run(args: argparse.Namespace) -> int:
    from botlab.maps.convert import WRITABLE, load_grid, save_grid
    from botlab.maps.errors import MapFormatError

    if args.map_command == "convert" and not args.output.lower().endswith(WRITABLE):
        raise MapFormatError(args.output, f"unknown output map type; use one of {', '.join(WRITABLE)}")
    grid = load_grid(args.map if args.map_command == "info" else args.input,
                     args.meters_per_cell, tuple(args.origin) if args.origin else None)
    if args.map_command == "info":
        _print_info(args.map, grid)
        return 0
    _check_outputs(args.input, args.output, args.force)
    written = save_grid(grid, args.output)
    print(f"wrote {', '.join(str(p) for p in written)} ({grid.width} x {grid.height} cells)")
    return 0


def _check_outputs(src: str, out: str, force: bool) -> None:
    """Every file the conversion writes: never an input (an image's .yaml, a .yaml's image); and the companion
    of a .pgm/.yaml pair that the user did not name is not replaced unless --force (or the pair exists whole)."""
    from pathlib import Path

    from botlab.errors import BotlabError
    from botlab.outputs import check_output

    src_p, out_p = Path(src), Path(out)
    inputs = [src_p] + [src_p.with_suffix(ext) for ext in (".yaml", ".yml", ".pgm", ".png")]
    inputs = [p for p in inputs if p == src_p or p.exists()]
    ext = out_p.suffix.lower()
    companion = {".pgm": out_p.with_suffix(".yaml"), ".yaml": out_p.with_suffix(".pgm"),
                 ".yml": out_p.with_suffix(".pgm")}.get(ext)
    check_output(out_p, inputs, "output")
    if companion is not None:
        check_output(companion, inputs, "companion file")
        if companion.exists() and not out_p.exists() and not force:  # replacing a whole pair is what was asked
            raise BotlabError(f"{companion} exists and would be replaced by this conversion (it writes the "
                              f"{out_p.suffix} and its {companion.suffix}): remove it, choose another name, or --force")


def _print_info(path: str, grid) -> None:
    counts = grid.counts()
    total = grid.cells.size
    mpc = grid.meters_per_cell
    print(f"map        {path}")
    print(f"size       {grid.width} x {grid.height} cells = {grid.width * mpc:g} x {grid.height * mpc:g} m")
    print(f"resolution {mpc:g} m/cell")
    print(f"origin     ({grid.origin_x:g}, {grid.origin_y:g})  lower-left corner of cell (0, 0)")
    print(f"extent     x {grid.origin_x:g} .. {grid.origin_x + grid.width * mpc:g}, "
          f"y {grid.origin_y:g} .. {grid.origin_y + grid.height * mpc:g} m")
    for name in ("occupied", "free", "unknown"):
        rule = {"occupied": "log-odds > 0", "free": "log-odds < 0", "unknown": "log-odds = 0"}[name]
        print(f"{name:<10} {counts[name]:>8}  ({100.0 * counts[name] / total:5.1f} %, {rule})")
    print(f"log-odds   min {int(grid.cells.min())}, max {int(grid.cells.max())}")
