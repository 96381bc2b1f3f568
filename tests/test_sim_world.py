"""World files, exact ray casting and clearance against slow obviously-correct references."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from botlab.errors import BotlabError
from botlab.sim.world import World, WorldFormatError, load_world, parse_world, world_names


def ref_raycast(x, y, angle, max_range, segments):
    """Per-segment Python loop: solve p + t d = a + u (b - a) with Cramer's rule."""
    dx, dy = math.cos(angle), math.sin(angle)
    best = max_range
    for x1, y1, x2, y2 in segments:
        ex, ey = x2 - x1, y2 - y1
        den = dx * ey - dy * ex
        if abs(den) < 1e-15:
            continue
        t = ((x1 - x) * ey - (y1 - y) * ex) / den
        u = ((x1 - x) * dy - (y1 - y) * dx) / den
        if t >= 0 and 0 <= u <= 1:
            best = min(best, t)
    return best


def ref_distance(x, y, segments):
    best = math.inf
    for x1, y1, x2, y2 in segments:
        # sample-free: project and clamp
        ex, ey = x2 - x1, y2 - y1
        u = max(0.0, min(1.0, ((x - x1) * ex + (y - y1) * ey) / (ex * ex + ey * ey)))
        best = min(best, math.hypot(x1 + u * ex - x, y1 + u * ey - y))
    return best


@pytest.mark.parametrize("name", ["empty", "arena", "maze"])
def test_shipped_worlds_load(name):
    world = load_world(name)
    assert world.segments.shape[1] == 4 and world.segments.dtype == np.float64
    assert world.distance_to_walls(world.start.x, world.start.y) > 0.3
    assert name in world_names()


def test_raycast_matches_reference():
    world = load_world("arena")
    rng = np.random.default_rng(1)
    for _ in range(20):
        x, y = rng.uniform(-4.8, 4.8, size=2)
        angles = rng.uniform(-np.pi, np.pi, size=50)
        got = world.raycast(x, y, angles, 12.0)
        want = [ref_raycast(x, y, a, 12.0, world.segments) for a in angles]
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)


def test_raycast_per_ray_origins_and_scalar():
    world = load_world("empty")
    xs = np.array([0.0, 1.0, -1.0])
    ranges = world.raycast(xs, np.zeros(3), np.zeros(3), 10.0)
    np.testing.assert_allclose(ranges, [2.0, 1.0, 3.0])
    assert world.raycast(0.0, 0.0, np.pi / 2, 10.0) == pytest.approx(2.0)
    assert world.raycast(0.0, 0.0, 0.0, 1.5) == pytest.approx(1.5)  # capped at max range


def test_raycast_hits_diagonal_and_collinear():
    world = World(np.array([[0.0, 1.0, 1.0, 2.0], [2.0, 0.0, 3.0, 0.0]]))
    assert world.raycast(0.0, 0.0, np.pi / 2, 5.0) == pytest.approx(1.0)  # endpoint of the diagonal
    assert world.raycast(0.0, 0.0, 0.0, 5.0) == pytest.approx(2.0)  # along a collinear wall: its near end


def test_distance_matches_reference_arrays():
    world = load_world("maze")
    rng = np.random.default_rng(2)
    xs, ys = rng.uniform(-2.5, 2.5, size=(2, 200))
    got = world.distance_to_walls(xs, ys)
    want = [ref_distance(x, y, world.segments) for x, y in zip(xs, ys)]
    np.testing.assert_allclose(got, want, atol=1e-12)
    grid = world.distance_to_walls(xs.reshape(10, 20), ys.reshape(10, 20))
    assert grid.shape == (10, 20)
    assert isinstance(world.distance_to_walls(0.0, 0.0), float)


def test_rasterize_marks_walls_one_cell_thick():
    world = load_world("empty")
    grid = world.rasterize(0.1, margin=0.5)
    assert grid.cells.dtype == np.int8
    occupied = grid.cells > 0
    # a 4 m square at 0.1 m: four walls of 40 cells, corners shared
    assert occupied.sum() == 4 * 40
    assert grid.cells[grid.height // 2, grid.width // 2] < 0


def test_rasterize_diagonal_is_4_connected():
    import cv2

    world = World(np.array([[0.03, 0.01, 2.97, 1.77]]))
    grid = world.rasterize(0.1, margin=0.2)
    wall = (grid.cells > 0).astype(np.uint8)
    n, _ = cv2.connectedComponents(wall, connectivity=4)
    assert n == 2  # background + one 4-connected wall


def test_reachable_free_area():
    maze = load_world("maze")
    full = maze.reachable_free_cells(0.05, 0.0)
    robot = maze.reachable_free_cells(0.05, 0.1)
    area = 0.05 * 0.05
    assert 14.0 < full.sum() * area < 16.0  # 4 m x 4 m less the wall cells
    assert 10.0 < robot.sum() * area < full.sum() * area
    # the maze is one connected region: every free cell inside the outer box is reachable
    inside = maze.reachable_free_cells(0.05, 0.0)
    assert inside.sum() == full.sum()
    # an enclosed box in the arena is not reachable
    arena = load_world("arena")
    spec = arena.grid_frame(0.05)
    reach = arena.reachable_free_cells(spec, 0.0)
    cx = int((1.4 - spec.origin_x) / 0.05)
    cy = int((1.3 - spec.origin_y) / 0.05)
    assert not reach[cy, cx]
    assert reach[int((0 - spec.origin_y) / 0.05), int((0 - spec.origin_x) / 0.05)]


@pytest.mark.parametrize("text, fragment", [
    ("wall 0 0 1\n", ":1: 'wall' takes 4 numbers"),
    ("box 0 0 1 1\nwal 0 0 1 1\n", ":2: unknown statement 'wal'"),
    ("# c\nwall 0 0 x 1\n", ":2: 'wall' needs numbers"),
    ("wall 0 0 0 0\n", ":1: wall has zero length"),
    ("box 0 0 0 1\n", ":1: box has zero width"),
    ("box -1 -1 1 1\nstart 0 0 0\nstart 0 0 0\n", ":3: a second 'start'"),
    ("wall 0 0 nan 1\n", ":1: non-finite"),
    ("# nothing\nstart 0 0 0\n", "no 'wall' or 'box'"),
    ("box -1 -1 1 1\nstart 1 0 0\n", "start pose lies on a wall"),
])
def test_world_format_errors(text, fragment):
    with pytest.raises(WorldFormatError) as err:
        parse_world(text, source="bad.world")
    assert fragment in str(err.value)
    assert isinstance(err.value, BotlabError)


def test_load_world_missing_and_from_path(tmp_path):
    with pytest.raises(BotlabError, match="known worlds"):
        load_world("no_such_world")
    path = tmp_path / "tiny.world"
    path.write_text("box -1 -1 1 1  # the walls\nstart 0.5 0 1.57\n")
    world = load_world(path)
    assert world.name == "tiny" and world.start.theta == pytest.approx(1.57)
    path.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(BotlabError):
        load_world(path)


def test_ground_truth_map_unknown_outside_and_write_map(tmp_path, capsys):
    from botlab.cli import main
    from botlab.maps import read_map

    arena = load_world("arena")
    grid = arena.rasterize(0.05, margin=0.1, unknown_outside=True)
    assert (grid.origin_x, grid.origin_y, grid.width, grid.height) == (-5.0, -5.0, 200, 200)  # the classic map
    inside_box = grid.cells[int((1.3 + 5) / 0.05), int((1.4 + 5) / 0.05)]
    assert inside_box == 0  # a closed box's inside is never seen
    assert grid.cells[100, 100] == -127 and (grid.cells[100, :4] > 0).any() and grid.cells[100, 0] == 0  # start free, west wall, outside
    path = tmp_path / "arena.map"
    assert main(["sim", "--world", "arena", "--write-map", str(path)]) == 0
    assert "enclosed free area" in capsys.readouterr().out
    again = read_map(path)
    assert np.array_equal(again.cells, grid.cells)
    shipped = read_map(Path(__file__).resolve().parents[1] / "maps" / "arena.map")
    assert np.array_equal(shipped.cells, grid.cells)  # maps/arena.map is up to date with arena.world
