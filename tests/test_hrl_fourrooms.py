"""FourRooms: the recorded layout, batched dynamics against MiniGrid's, observations, and the ground truth."""

from __future__ import annotations

import numpy as np
import pytest

from grasp_affordance.errors import InputError
from hrl.fourrooms import (
    IMAGE_SIZE,
    ROOM_CENTRES,
    FourRoomsConfig,
    FourRoomsDomain,
    distances_to,
    load_layout,
    resize_bilinear,
    shortest_path_actions,
    step_poses,
    to_observation,
)
from hrl.fourrooms.layout import make_minigrid_env

# minigrid 3.2.0, MiniGrid-FourRooms-v0 reset with seed 42 (the authors' ReseedWrapper seed).
LAYOUT_42 = """\
###################
#.................#
#........#........#
#........#...G....#
#........#........#
#........#........#
#........#........#
#........#........#
#........#........#
#######.#######.###
#........#........#
#........#........#
#........#........#
#.................#
#........#........#
#........#........#
#........#........#
#........#........#
###################"""


@pytest.fixture(scope="module")
def domain() -> FourRoomsDomain:
    return FourRoomsDomain(FourRoomsConfig())


def test_layout_of_seed_42_is_the_recorded_one(domain: FourRoomsDomain) -> None:
    layout = domain.layout
    assert layout.ascii() == LAYOUT_42
    assert layout.goal_tile == (13, 3)
    assert layout.agent_start == (8, 16) and layout.agent_dir == 0
    # 260 empty cells without the Goal tile (the default), 259 with it (the authors' count).
    assert domain.n_starts == 260
    assert FourRoomsDomain(FourRoomsConfig(keep_goal_tile=True), layout).n_starts == 259
    for x, y in ROOM_CENTRES:
        assert not layout.walls[y, x]


def test_batched_dynamics_match_minigrid_step() -> None:
    layout = load_layout(42)
    env = make_minigrid_env()
    rng = np.random.default_rng(0)
    cells = layout.free_cells(keep_goal_tile=True)
    for _ in range(5):
        env.reset(seed=42)  # type: ignore[attr-defined]
        cell = cells[rng.integers(len(cells))]
        env.agent_pos = (int(cell[0]), int(cell[1]))  # type: ignore[attr-defined]
        c, d = cell[None].copy(), np.array([0])
        for a in rng.integers(0, 7, 40):
            _, _, terminated, _, _ = env.step(int(a))  # type: ignore[attr-defined]
            c, d = step_poses(layout.walls, c, d, np.array([a]))
            assert tuple(int(v) for v in env.agent_pos) == (c[0, 0], c[0, 1])  # type: ignore[attr-defined]
            assert int(env.agent_dir) == d[0]  # type: ignore[attr-defined]
            if terminated:  # walked onto the Goal tile
                assert (c[0, 0], c[0, 1]) == layout.goal_tile
                break


def _oracle(domain: FourRoomsDomain):  # type: ignore[no-untyped-def]
    w, h = domain.layout.width, domain.layout.height
    dists = [distances_to(domain.layout, (int(x), int(y))) for x, y in domain.subgoals]

    def act(states: np.ndarray, goals: np.ndarray) -> np.ndarray:
        cells = np.stack([states[:, :w].argmax(1), states[:, w : w + h].argmax(1)], axis=1)
        dirs = states[:, w + h :].argmax(1)
        goal_cells = np.stack([goals[:, :w].argmax(1), goals[:, w:].argmax(1)], axis=1)
        out = np.zeros(len(states), dtype=np.int64)
        for o, sg in enumerate(domain.subgoals):
            sel = np.all(goal_cells == sg, axis=1)
            out[sel] = shortest_path_actions(domain.layout, dists[o], cells[sel], dirs[sel])
        return out

    return act


def test_shortest_path_policy_succeeds_from_every_start_for_every_option(domain: FourRoomsDomain) -> None:
    scored = ~domain.start_satisfies()
    starts, options = np.nonzero(scored)
    assert len(starts) == 260 * 4 - 4  # each centre cell is skipped for its own option
    rollouts = domain.rollout(starts, options, _oracle(domain), np.random.default_rng(0))
    assert all(r.success for r in rollouts)  # the true initiation-set size is 1
    assert max(len(r) for r in rollouts) <= domain.horizon
    r = rollouts[0]
    assert np.array_equal(r.positions[-1], domain.subgoals[r.option])
    assert r.reached[-1] and not r.reached[:-1].any()
    np.testing.assert_array_equal(domain.her_successes(r), r.reached)


def test_pixel_observations_are_minigrid_renders(domain: FourRoomsDomain) -> None:
    pixels = FourRoomsDomain(FourRoomsConfig(obs="pixels"), domain.layout)
    starts = pixels.start_states()
    assert starts.shape == (260, 1, IMAGE_SIZE, IMAGE_SIZE) and starts.dtype == np.uint8
    env = make_minigrid_env()
    env.reset(seed=42)  # type: ignore[attr-defined]
    env.grid.set(13, 3, None)  # type: ignore[attr-defined]
    i = 17
    env.agent_pos = tuple(int(v) for v in pixels.cells[i])  # type: ignore[attr-defined]
    env.agent_dir = 0  # type: ignore[attr-defined]
    frame = env.get_frame(highlight=True, tile_size=8)  # type: ignore[attr-defined]
    np.testing.assert_array_equal(starts[i, 0], to_observation(frame))
    assert len({starts[j].tobytes() for j in range(0, 260, 13)}) == 20  # every cell looks different
    assert pixels.option_goals().shape == (4, 1, IMAGE_SIZE, IMAGE_SIZE)


def test_bilinear_resize_keeps_constants_and_linear_ramps() -> None:
    const = np.full((152, 152, 3), 77, dtype=np.uint8)
    np.testing.assert_allclose(resize_bilinear(const, 84, 84), 77.0)
    ramp = np.tile(np.arange(16, dtype=np.float64), (4, 1))
    out = resize_bilinear(ramp, 4, 8)  # halving: each output pixel is the mean of two inputs
    np.testing.assert_allclose(out, np.tile(np.arange(8) * 2 + 0.5, (4, 1)))
    rgb = np.stack([ramp.T, ramp.T, 2 * ramp.T], axis=2)  # a ramp along y, per channel
    out = resize_bilinear(rgb, 8, 2)
    np.testing.assert_allclose(out[:, 0, 0], np.arange(8) * 2 + 0.5)
    np.testing.assert_allclose(out[:, 1, 2], 2 * (np.arange(8) * 2 + 0.5))


def _centre_aligned_bilinear(image: np.ndarray, height: int, width: int) -> np.ndarray:
    """The hand-written resize FourRooms images were made with before OpenCV's: centre-aligned, edges clipped."""

    def axis(n_in: int, n_out: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        src = np.clip((np.arange(n_out) + 0.5) * (n_in / n_out) - 0.5, 0.0, n_in - 1.0)
        lo = np.floor(src).astype(np.int64)
        return lo, np.minimum(lo + 1, n_in - 1), src - lo

    img = np.asarray(image, dtype=np.float64)
    y0, y1, wy = axis(img.shape[0], height)
    x0, x1, wx = axis(img.shape[1], width)
    wy_, wx_ = wy.reshape((-1,) + (1,) * (img.ndim - 1)), wx.reshape((-1,) + (1,) * (img.ndim - 2))
    top = img[y0][:, x0] * (1 - wx_) + img[y0][:, x1] * wx_
    bottom = img[y1][:, x0] * (1 - wx_) + img[y1][:, x1] * wx_
    return top * (1 - wy_) + bottom * wy_


def test_opencv_resize_equals_the_former_hand_written_one() -> None:
    rng = np.random.default_rng(0)
    for shape, size in (((152, 152, 3), (84, 84)), ((7, 9), (3, 5)), ((16, 4, 3), (40, 2))):
        image = rng.integers(0, 256, shape).astype(np.uint8)
        np.testing.assert_allclose(
            resize_bilinear(image, *size), _centre_aligned_bilinear(image, *size), atol=1e-9
        )


def test_observations_are_those_of_the_former_resize(domain: FourRoomsDomain) -> None:
    env = make_minigrid_env()
    env.reset(seed=domain.layout.seed)  # type: ignore[attr-defined]
    for x, y in domain.layout.free_cells(True)[::40]:
        env.agent_pos, env.agent_dir = (int(x), int(y)), int(x + y) % 4  # type: ignore[attr-defined]
        frame = env.get_frame(highlight=True, tile_size=8)  # type: ignore[attr-defined]
        former = np.clip(np.rint(_centre_aligned_bilinear(frame, 84, 84).mean(axis=2)), 0, 255).astype(
            np.uint8
        )
        np.testing.assert_array_equal(to_observation(frame), former)


def test_symbolic_encodings_and_input_errors(domain: FourRoomsDomain) -> None:
    s = domain.start_states()
    assert s.shape == (260, 42) and np.all(s.sum(axis=1) == 3)
    norm = FourRoomsDomain(FourRoomsConfig(encoding="normalised"), domain.layout)
    assert norm.start_states().shape == (260, 4) and norm.option_goals().shape == (4, 2)
    assert domain.start_satisfies().sum() == 4
    with pytest.raises(InputError):
        FourRoomsConfig(obs="rgb")  # type: ignore[arg-type]
    with pytest.raises(InputError):
        FourRoomsConfig(horizon=0)
    with pytest.raises(InputError):
        domain.rollout(np.array([0, 1]), np.array([0]), _oracle(domain), np.random.default_rng(0))
    with pytest.raises(InputError):
        domain.rollout(np.array([260]), np.array([0]), _oracle(domain), np.random.default_rng(0))
