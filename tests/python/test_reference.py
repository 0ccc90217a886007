# SPDX-License-Identifier: GPL-3.0-or-later
# Copyright (C) 2026 The pymeshlab_ext authors
"""The NumPy reference on its own: the equations and edge-case policies it promises."""
import numpy as np
import pytest

from pymeshlab_ext import pipelines, reference as ref

from conftest import (canopy_before_wall, dashed_wire_over_a_plane, ground_with_crowns, random_plane_with_strays,
                      scan_with_lone_pairs, scan_with_veil, sphere_with_dense_cap, station_scan, strays_over_plane,
                      wall_through_a_slot)


def noisy_sphere(n, sigma, seed):
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True) * (1 + sigma * rng.normal(size=(n, 1)))


def test_neighbors_match_brute_force_and_exclude_self():
    pts = np.random.default_rng(0).random((300, 3))
    dist, idx = ref.neighbors(pts, 7)
    full = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    np.fill_diagonal(full, np.inf)
    np.testing.assert_allclose(dist, np.sort(full, axis=1)[:, :7], rtol=1e-12)
    assert not (idx == np.arange(300)[:, None]).any()


def test_literal_reading_is_bounded_by_one_minus_inverse_e_and_scale_free():
    pts = noisy_sphere(2000, 0.01, 1)
    pts = np.vstack([pts, [[3.0, 0, 0], [0, 4.0, 0]]])
    pro, _ = ref.local_density(pts, 30, "point")
    assert pro.max() <= 1 - np.exp(-1) + 1e-12
    # The far points are not told apart: that is why the literal reading is not the default.
    assert pro[-2:].max() < np.percentile(pro[:-2], 99.9) + 0.05
    np.testing.assert_allclose(ref.local_density(pts * 1e3, 30, "point")[0], pro, atol=1e-12)


def test_neighborhood_scale_separates_far_points():
    pts = np.vstack([noisy_sphere(2000, 0.01, 2), [[3.0, 0, 0], [0, 4.0, 0]]])
    pro, detached = ref.local_density(pts, 30, "neighborhood")
    assert pro[-2:].min() > 0.95 > pro[:-2].max()
    assert (pro[-2:] >= ref.automatic_threshold(pro, "neighborhood")).all()
    assert not detached.any()  # the graph links the far points to none and leaves them to their density


def test_duplicate_stacks_have_probability_zero():
    pts = np.tile([[1.0, 2.0, 3.0]], (20, 1))
    for scale in ref.DENSITY_SCALES:
        pro, detached = ref.local_density(pts, 5, scale)
        assert (pro == 0).all() and not detached.any()


def test_automatic_threshold_floor_and_empty():
    assert ref.automatic_threshold([], "neighborhood") == 1.0
    assert ref.automatic_threshold(np.zeros(50), "global") == pytest.approx(0.05)
    assert ref.automatic_threshold(np.zeros(50)) == ref.automatic_threshold([]) == pytest.approx(1 - np.exp(-4))


def test_projection_flattens_noise_and_keeps_planes():
    rng = np.random.default_rng(3)
    plane = np.c_[rng.random((2000, 2)), np.zeros(2000)]
    np.testing.assert_allclose(ref.project_to_local_planes(plane, 10), plane, atol=1e-12)
    noisy = plane + np.c_[np.zeros((2000, 2)), 0.003 * rng.normal(size=2000)]  # a seventh of the spacing
    paper = ref.project_to_local_planes(noisy, 10, **pipelines.PAPER_PROJECTION)
    assert np.abs(paper[:, 2]).mean() < 0.5 * np.abs(noisy[:, 2]).mean()
    # The defaults move only the points beyond two of their neighbours' sigmas, each closer to the plane.
    default = ref.project_to_local_planes(noisy, 10)
    moved = np.any(default != noisy, axis=1)
    assert 0.02 < moved.mean() < 0.12
    assert np.mean(np.abs(default[moved, 2]) < np.abs(noisy[moved, 2])) > 0.9


@pytest.mark.parametrize("k", [0, -1, 10])
def test_bad_k_is_rejected(k):
    with pytest.raises(ValueError, match="k_neighbors"):
        ref.local_density(np.random.default_rng(4).random((10, 3)), k)


def test_non_finite_points_are_rejected_with_their_count():
    pts = np.random.default_rng(5).random((20, 3))
    pts[3, 1] = np.nan
    pts[7, 0] = np.inf
    with pytest.raises(ValueError, match="2 coordinates"):
        ref.local_density(pts, 5)


def test_flat_group_bound_passes_few_random_blobs_and_every_sheet():
    rng = np.random.default_rng(3)
    for size in (4, 5, 6, 8, 10, 15, 20, 29):
        blobs = rng.normal(size=(4000, size, 3))
        sheets = blobs * np.array([1.0, 1.0, 0.01 if size > 4 else 0.001])  # 4 points: only the flattest
        blobs_flat = np.mean([ref._is_flat_group(p, np.arange(size)) for p in blobs])
        below_scatter = np.mean([ref._surface_variation(p, np.array([0]), np.arange(1, size)[None])[0]
                                 < ref.MIN_GROUP_SCATTER for p in blobs])
        if size in (5, 20):  # README: most 5-point blobs lie below MIN_GROUP_SCATTER, few 20-point ones
            assert below_scatter > 0.5 if size == 5 else below_scatter < 0.04, (size, below_scatter)
        # About 1 in 20 for the fewest points, fewer for more.
        assert (0.02 if size <= 10 else 0.0) <= blobs_flat <= 0.07, (size, blobs_flat)
        assert all(ref._is_flat_group(p, np.arange(size)) for p in sheets[:200])
    assert ref.flat_group_bound(30) == ref.flat_group_bound(1000) == ref.MIN_GROUP_SCATTER
    assert 0.0 < ref.flat_group_bound(4) < 1e-4  # 4 points on a line or a plane still are a line or a plane


def test_small_groups_near_a_kept_part_stay():
    points = ground_with_crowns()  # ground 0–1599, crowns 1600–1624 (low) and 1625–1649 (by it), blob 1650–1674
    _, detached = ref.local_density(points)
    assert not detached[:1650].any()
    assert detached[1650:1675].all()  # its own strays (1675–1678) are no part to attach to
    # Attached only to what the δ keeps: at 0.5 the whole ground is sparse, and the crowns go (as small groups
    # where their density keeps them).
    assert ref.select_outliers(points, prob_threshold=0.5)["selected"][1600:1675].all()
    # The second crown stays only through the first.
    assert ref.local_density(np.delete(points, np.arange(1600, 1625), axis=0))[1][1600:1625].all()


def test_strays_above_a_surface_go_with_their_company_round_by_round(monkeypatch):
    points = strays_over_plane()
    strays = np.arange(len(points)) >= 6400
    band = strays & (points[:, 2] >= 0.3) & (points[:, 2] < 0.5)  # 66 strays, 8 of them sparse
    reasons = ref.select_outliers(points)["reasons"]
    assert (reasons[~strays] == 0).all()
    assert (reasons[band] != 0).sum() >= 30  # 35
    assert (reasons[strays & (points[:, 2] >= 0.6)] == 0).all()  # the rounds reach so far and no farther (tiled runs)
    monkeypatch.setattr(ref, "STRAY_COMPANY_ROUNDS", 1)
    assert (ref.select_outliers(points)["reasons"][band] != 0).sum() <= 22  # 19


def test_the_sparse_side_of_a_curved_density_gradient_stays_on_its_quadric(monkeypatch):
    points = sphere_with_dense_cap()
    surface = np.arange(len(points)) < len(points) - 20
    reasons = ref.select_outliers(points)["reasons"]
    assert not (reasons[surface] == 1).any()
    assert (reasons[~surface] != 0).all()
    monkeypatch.setattr(ref, "DENSE_SURFACE_CURVED_SHARE", 0.0)  # the plane alone
    assert (ref.select_outliers(points)["reasons"][surface] == 1).sum() >= 8  # 11


def test_a_lone_point_of_a_random_sampling_stays_on_the_sheet_of_its_neighbours(monkeypatch):
    points = random_plane_with_strays()
    surface = np.arange(len(points)) < 20000
    reasons = ref.select_outliers(points)["reasons"]
    assert not reasons[surface].any()
    assert (reasons[~surface] != 0).sum() >= 17  # 19
    monkeypatch.setattr(ref, "_on_sheet", lambda *args: False)
    assert (ref.select_outliers(points)["reasons"][surface] == 2).sum() <= 2  # 1: pairs and triples attach
    monkeypatch.setattr(ref, "MIN_SEEKING_GROUP", ref.MIN_ATTACHED_GROUP)  # as before they could
    assert (ref.select_outliers(points)["reasons"][surface] == 2).sum() >= 5  # 7


def test_a_veil_along_the_line_of_sight_goes_from_fewer_steps(monkeypatch):
    points, mixed = scan_with_veil()
    veil, _ = ref.veil_points(points, 50, [0.0, 0.0, 0.0])
    assert not veil[~mixed].any()  # the plate, the wall and the plate's edge stay
    monkeypatch.setattr(ref, "VEIL_UNCONTINUED_RATIO", np.inf)  # the sheet test alone
    sheet, _ = ref.veil_points(points, 50, [0.0, 0.0, 0.0])
    monkeypatch.setattr(ref, "VEIL_SHEET_RATIO", ref.VEIL_RATIO)  # as before the sheet test
    before, _ = ref.veil_points(points, 50, [0.0, 0.0, 0.0])
    assert sheet[mixed].mean() >= before[mixed].mean() + 0.1  # 86 of 123 against 72


def test_a_point_no_adjacent_ray_continues_is_a_veil_point_from_one_step(monkeypatch):
    points, mixed = scan_with_veil()
    # A rail bar 2 m before the plate, hit on every other row: its nearest neighbours, two steps away, do not
    # continue it either, but lie at its range.
    rows = np.arange(-0.1, 0.1, 0.008)
    bar = np.stack([np.full_like(rows, 4.0), np.full_like(rows, 0.4), 4.0 * np.tan(rows)], axis=1)
    points = np.vstack([points, bar])
    veil, _ = ref.veil_points(points, 50, [0.0, 0.0, 0.0])
    assert not veil[len(mixed):].any() and not veil[:len(mixed)][~mixed].any()
    monkeypatch.setattr(ref, "VEIL_UNCONTINUED_RATIO", np.inf)
    continued_or_not, _ = ref.veil_points(points, 50, [0.0, 0.0, 0.0])
    found, before = veil[:len(mixed)][mixed].mean(), continued_or_not[:len(mixed)][mixed].mean()
    assert found >= before + 0.1, (found, before)  # 106 of 123 against 86


def test_a_mixed_pixel_no_adjacent_ray_continues_is_a_veil_point_among_others(monkeypatch):
    points, mixed = scan_with_veil()
    # Mixed pixels on the two columns beside the edge's too: in space, a mixed pixel's nearest neighbours are then
    # mostly mixed pixels on nearby rays, some at about its range; its adjacent rays are not.
    rng = np.random.default_rng(5)
    rays = points / np.linalg.norm(points, axis=1, keepdims=True)
    azimuth = np.arctan2(rays[:, 1], rays[:, 0])
    beside = (np.abs(np.abs(azimuth) - 0.004) < 0.001) & (rng.random(len(points)) < 0.8)
    near, far = 6.0 / rays[beside, 0], 10.0 / rays[beside, 0]
    points = points.copy()
    points[beside] = rays[beside] * (near + rng.uniform(0.15, 0.85, beside.sum()) * (far - near))[:, None]
    mixed = mixed | beside
    veil, _ = ref.veil_points(points, 50, [0.0, 0.0, 0.0])
    assert not veil[~mixed].any()  # the plate, its edge and the wall stay
    monkeypatch.setattr(ref, "VEIL_RAY_FLATNESS", -1.0)  # without the nearest rays' test
    before, _ = ref.veil_points(points, 50, [0.0, 0.0, 0.0])
    assert veil[mixed].mean() >= before[mixed].mean() + 0.05, (veil[mixed].mean(), before[mixed].mean())  # 172 of 196, 157


def test_two_mixed_pixels_that_continue_only_each_other_are_veil_points(monkeypatch):
    points, labels = scan_with_lone_pairs()
    veil, _ = ref.veil_points(points, 50, [0.0, 0.0, 0.0])
    assert not veil[labels != 1].any()  # the plate, its edge, the wall and the bar's lone pairs stay
    monkeypatch.setattr(ref, "VEIL_PAIR_STEPS", 0.0)  # a lone pair's continuation counts
    before, _ = ref.veil_points(points, 50, [0.0, 0.0, 0.0])
    assert veil[labels == 1].mean() >= 0.9 and not before[labels == 1].any(), (veil[labels == 1].mean(),
                                                                               before[labels == 1].mean())


def test_two_returns_seen_through_a_slot_in_a_nearer_panel_stay():
    points = wall_through_a_slot()
    veil, _ = ref.veil_points(points, 50, [0.0, 0.0, 0.0])
    assert not veil.any(), np.flatnonzero(veil)  # without the farther return a lone pair needs, the slot's two go


def test_a_crowns_front_leaves_stay_where_nothing_lies_before_them(monkeypatch):
    points, labels = canopy_before_wall()
    leaves, mixed = labels == 0, labels == 2
    removed = ref.select_outliers(points, viewpoint=[0.0, 0.0, 0.0])["reasons"] != 0
    monkeypatch.setattr(ref, "NEAR_SIDE_REMOVED_SHARE", 0.0)  # without the near side test
    before = ref.select_outliers(points, viewpoint=[0.0, 0.0, 0.0])["reasons"] != 0
    assert removed[leaves].sum() <= 0.5 * before[leaves].sum(), (removed[leaves].sum(), before[leaves].sum())  # 17, 41
    assert removed[mixed].sum() >= before[mixed].sum() - 3  # 175 of 880 against 176: a mixed pixel has its nearer
    assert not removed[labels == 1].any()                   # surface on an adjacent ray


def test_the_station_of_a_scan_is_estimated_and_evenly_sampled_clouds_have_none():
    points, mixed = station_scan((3.0, -2.0, 1.0))
    estimate = ref.estimate_viewpoint(points)
    assert estimate["found"] and estimate["spread"] < 0.5 * ref.VIEWPOINT_MAX_SPREAD
    # The ground's row gaps are a step times the range's horizontal part: the fit leans towards it.
    assert np.linalg.norm(estimate["position"] - [3.0, -2.0, 1.0]) < 1.0
    veil, _ = ref.veil_points(points, 50, estimate["position"])
    truth, _ = ref.veil_points(points, 50, [3.0, -2.0, 1.0])
    assert not veil[~mixed].any() and veil[mixed].sum() >= truth[mixed].sum() - 1
    rng = np.random.default_rng(3)
    for cloud in (rng.random((3000, 3)), rng.normal(size=(3000, 3))):
        assert not ref.estimate_viewpoint(cloud)["found"]
    # Two stations 2.2 apart, merged: the gaps follow neither.
    merged = np.vstack([points, station_scan((5.0, -1.0, 1.0))[0]])
    assert not ref.estimate_viewpoint(merged)["found"]
    # Seen from far off, the ranges hardly vary: the station is not placed.
    far = ref.estimate_viewpoint(scan_with_veil()[0])
    assert not far["found"] and far["range_ratio"] < ref.VIEWPOINT_MIN_RANGE_RATIO


def test_a_dashed_wire_is_a_structure_to_its_ends_and_a_stray_is_not():
    points = dashed_wire_over_a_plane()
    chosen = ref.select_outliers(points)
    wire = slice(6400, 6412)
    assert (chosen["pro"][wire] >= chosen["threshold"]).all()  # sparse for the plane under it
    # Two of its points or more on each side, or, for the last two at each end, on a neighbour's line that has.
    assert chosen["structure"][wire].all()
    ends = np.r_[0, 1, 10, 11]
    assert not ref._on_line(points, ref.neighbors(points, ref.LINE_NEIGHBORS)[1][6400 + ends], 6400 + ends, None).any()
    assert chosen["reasons"][6412] == 1 and not chosen["structure"][6412]
    # Seen along the wire, its line is a line of sight: no structure (mixed pixels line up along their rays).
    along = ref.select_outliers(points, viewpoint=[-3.0, 0.4, 0.3])
    assert not along["structure"][wire].any()


def test_a_wires_last_point_stays_where_a_post_crowds_its_line_out_of_its_nearest():
    points = dashed_wire_over_a_plane(pole=True)
    last, line = 6411, ref.neighbors(points, ref.LINE_NEIGHBORS)[1]
    assert np.intersect1d(line[last], np.arange(6400, 6411)).tolist() == [6410]  # the post's points crowd the rest out
    assert not ref._ends_line(points, line, np.array([last]), None)[0]  # no line of its nearest runs through it
    chosen = ref.select_outliers(points)
    assert chosen["pro"][last] >= chosen["threshold"] and chosen["structure"][last]  # the third from last sees it
    assert (chosen["reasons"][6400:6412] == 0).all()
    assert chosen["reasons"][6412] == 1
