"""The SLAM settings that `botlab slam` and `botlab replay` share: parameters, mode and map from flags.

Not a command (the CLI loader lists commands by name); a helper both commands call inside run().
`settings_from_config` is the same logic on an already-read config table, for callers that hold
parameters rather than a file (batch evaluation).
"""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any

from botlab.config import from_dict, load_toml, override
from botlab.errors import BotlabError


def slam_settings(args: argparse.Namespace, offline: bool = False):
    """(SlamParams, SlamNodeParams, SlamMode, map grid or None) from --config, --particles,
    --lidar-direction, --global, --mode and --map, validated, with errors that say what to do.
    offline (log replay): parallel scoring from fewer particles (params.offline), unless configured."""
    config = load_toml(args.config) if args.config else {}
    return settings_from_config(config, particles=args.particles, lidar_direction=args.lidar_direction,
                                global_localization=args.global_localization, mode=args.mode,
                                map_path=args.map, offline=offline)


def settings_from_config(config: dict[str, Any], *, particles: int | None = None, lidar_direction: str | None = None,
                         global_localization: bool = False, mode: str = "full", map_path: str | None = None,
                         offline: bool = False):
    """slam_settings on a config dict ([slam] and [slam_node] tables; other tables are left alone)."""
    from botlab.slam import params as slam_params
    from botlab.slam.node import SlamNodeParams, parse_mode
    from botlab.slam.params import SlamMode, SlamParams

    table = config.get("slam", {})
    table = table if isinstance(table, dict) else {}
    params = override(from_dict(SlamParams, table, "[slam] "), num_particles=particles)
    if offline:
        params = slam_params.offline(params, set(table))  # unless the config set parallel_min_work itself
    node_table = config.get("slam_node", {})
    node_params = override(from_dict(SlamNodeParams, node_table if isinstance(node_table, dict) else {}, "[slam_node] "),
                           lidar_direction=lidar_direction)
    if global_localization:
        node_params = dataclasses.replace(node_params, global_localization=True)
    try:
        params.validate()
    except ValueError as exc:
        raise BotlabError(f"bad SLAM parameter: {exc}") from None
    mode = parse_mode(mode)
    grid = None
    if map_path:
        from botlab.maps import read_map

        grid = read_map(map_path)
    elif mode == SlamMode.LOCALIZATION_ONLY:
        raise BotlabError("--mode localization needs --map FILE.map")
    return params, node_params, mode, grid
