"""The SLAM settings that `botlab slam` and `botlab replay` share: parameters, mode and map from flags.

Not a command (the CLI loader lists commands by name); a helper both commands call inside run().
"""

from __future__ import annotations

import argparse
import dataclasses

from botlab.config import from_dict, load_toml, override
from botlab.config import table as config_table
from botlab.errors import BotlabError


def slam_settings(args: argparse.Namespace, offline: bool = False):
    """(SlamParams, SlamNodeParams, SlamMode, map grid or None) from --config, --particles,
    --lidar-direction, --global, --mode and --map, validated, with errors that say what to do.
    offline (log replay): parallel scoring from fewer particles (params.offline), unless configured."""
    from botlab.slam import params as slam_params
    from botlab.slam.node import SlamNodeParams, parse_mode
    from botlab.slam.params import SlamMode, SlamParams

    config = load_toml(args.config) if args.config else {}
    table = config_table(config, "slam", args.config or "")
    params = override(from_dict(SlamParams, table, "[slam] "), num_particles=args.particles)
    if offline:
        params = slam_params.offline(params, set(table))  # unless the config set parallel_min_work itself
    node_table = config_table(config, "slam_node", args.config or "")
    node_params = override(from_dict(SlamNodeParams, node_table, "[slam_node] "),
                           lidar_direction=args.lidar_direction)
    if args.global_localization:
        node_params = dataclasses.replace(node_params, global_localization=True)
    try:
        params.validate()
    except ValueError as exc:
        raise BotlabError(f"bad SLAM parameter: {exc}") from None
    mode = parse_mode(args.mode)
    grid = None
    if args.map:
        from botlab.maps import read_map

        grid = read_map(args.map)
    elif mode == SlamMode.LOCALIZATION_ONLY:
        raise BotlabError("--mode localization needs --map FILE.map")
    return params, node_params, mode, grid
