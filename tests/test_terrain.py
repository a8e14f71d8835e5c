"""Tests of gripwalk.world.terrain: fractal synthesis, interpolation, queries, mesh, validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import RectBivariateSpline

from gripwalk.errors import ConfigurationError
from gripwalk.world.terrain import Terrain


@pytest.fixture(scope="module")
def rough() -> Terrain:
    return Terrain.fractal(seed=3, roughness=0.01, hurst=0.8, resolution=64)


def _interior_points(terrain: Terrain, count: int, seed: int = 0) -> tuple[np.ndarray, ...]:
    """Random points strictly inside the extent, off the grid nodes."""
    x0, x1, y0, y1 = terrain.extent
    rng = np.random.default_rng(seed)
    margin = 0.01 * (x1 - x0)
    x = rng.uniform(x0 + margin, x1 - margin, count)
    y = rng.uniform(y0 + margin, y1 - margin, count)
    return x, y


# ------------------------------------------------------------------ synthesis
@pytest.mark.parametrize("seed", [0, 1, 42])
@pytest.mark.parametrize("roughness", [0.001, 0.01, 0.05])
def test_fractal_meets_requested_rms_roughness(seed: int, roughness: float) -> None:
    terrain = Terrain.fractal(seed=seed, roughness=roughness, resolution=64)
    measured = np.sqrt(np.mean((terrain.heights - terrain.heights.mean()) ** 2))
    assert measured == pytest.approx(roughness, rel=0.05), f"seed={seed}, roughness={roughness}"
    assert terrain.roughness_rms == pytest.approx(measured, rel=1e-12)
    assert abs(terrain.heights.mean()) < 1e-12


def test_flat_and_zero_roughness_give_constant_heights() -> None:
    assert np.array_equal(Terrain.flat().heights, np.zeros((8, 8)))
    assert np.array_equal(Terrain.flat(height=0.25).heights, np.full((8, 8), 0.25))
    zero = Terrain.fractal(roughness=0.0, resolution=16)
    assert np.array_equal(zero.heights, np.zeros((16, 16)))
    assert zero.roughness_rms == 0.0
    assert Terrain.flat(height=0.25).height(0.3, -0.2) == pytest.approx(0.25, abs=1e-14)


def _radial_power_spectrum(heights: np.ndarray) -> np.ndarray:
    """Radially averaged periodogram of a square field, indexed by integer wavenumber bin."""
    n = heights.shape[0]
    window = np.outer(np.hanning(n), np.hanning(n))
    power = np.abs(np.fft.fft2((heights - heights.mean()) * window)) ** 2
    freq = np.fft.fftfreq(n) * n
    bins = np.rint(np.hypot(freq[:, None], freq[None, :])).astype(int).ravel()
    return np.bincount(bins, power.ravel()) / np.bincount(bins)


@pytest.mark.parametrize("hurst", [0.5, 0.8])
def test_power_spectrum_slope_matches_hurst_exponent(hurst: float) -> None:
    n = 256
    spectra = [
        _radial_power_spectrum(Terrain.fractal(seed=s, hurst=hurst, resolution=n).heights)
        for s in range(6)
    ]
    power = np.mean(spectra, axis=0)
    # Fit over the mid band: 4x the fundamental up to a quarter of Nyquist (bins 4..n/8).
    band = np.arange(4, n // 8 + 1)
    slope = np.polyfit(np.log(band), np.log(power[band]), 1)[0]
    expected = -(2.0 * hurst + 2.0)
    # Tolerance 0.15: the cropped (non-periodic) field is Hann-windowed against edge
    # leakage; over 20 independent groups of 6 seeds the fitted slope had a mean within
    # 0.02 of the expected value and a standard deviation of 0.05, so 0.15 is ~3 sigma,
    # while a wrong exponent (e.g. amplitude |k|^-(2H+2)) is off by >= 1.
    assert slope == pytest.approx(expected, abs=0.15), f"hurst={hurst}: slope {slope:.3f}"


def test_same_seed_identical_different_seed_different() -> None:
    a = Terrain.fractal(seed=7, resolution=32)
    b = Terrain.fractal(seed=7, resolution=32)
    c = Terrain.fractal(seed=8, resolution=32)
    assert np.array_equal(a.heights, b.heights)
    assert not np.array_equal(a.heights, c.heights)
    assert (a.seed, c.seed, Terrain.flat().seed) == (7, 8, None)


def test_grid_follows_size_center_and_resolution() -> None:
    terrain = Terrain.fractal(size=(1.0, 0.5), center=(0.2, -0.1), resolution=20)
    assert terrain.heights.shape == (20, 20)
    assert terrain.extent == pytest.approx((-0.3, 0.7, -0.35, 0.15), abs=1e-15)
    assert np.allclose(np.diff(terrain.x), 1.0 / 19) and np.allclose(np.diff(terrain.y), 0.5 / 19)


def test_arrays_are_read_only(rough: Terrain) -> None:
    for array in (rough.x, rough.y, rough.heights):
        with pytest.raises(ValueError, match="read-only"):
            array[0] = 1.0


def test_constructor_copies_inputs() -> None:
    x, y = np.linspace(0.0, 1.0, 5), np.linspace(0.0, 1.0, 6)
    z = np.zeros((5, 6))
    terrain = Terrain(x, y, z)
    z[2, 2] = 1.0
    assert terrain.heights[2, 2] == 0.0
    assert "Terrain(5x6 nodes" in repr(terrain)


# -------------------------------------------------------------- interpolation
def test_interpolation_is_exact_at_grid_nodes(rough: Terrain) -> None:
    gx, gy = np.meshgrid(rough.x, rough.y, indexing="ij")
    np.testing.assert_allclose(rough.height(gx, gy), rough.heights, rtol=0, atol=1e-12)


def test_height_between_nodes_is_finite_and_bounded(rough: Terrain) -> None:
    x, y = _interior_points(rough, 2000)
    z = rough.height(x, y)
    assert z.shape == (2000,) and np.all(np.isfinite(z))
    span = np.ptp(rough.heights)
    assert np.all(z >= rough.heights.min() - 0.5 * span)
    assert np.all(z <= rough.heights.max() + 0.5 * span)


def test_height_scalar_and_broadcast_shapes(rough: Terrain) -> None:
    assert isinstance(rough.height(0.1, 0.0), float)
    assert rough.height(np.array([[0.1], [0.2]]), np.array([0.0, 0.1, 0.2])).shape == (2, 3)
    hx, hy = rough.gradient(0.1, 0.0)
    assert isinstance(hx, float) and isinstance(hy, float)
    assert rough.normal(0.1, 0.0).shape == (3,)
    assert rough.normal(np.zeros((4, 1)) + 0.1, np.zeros(5)).shape == (4, 5, 3)


def test_gradient_matches_central_finite_differences(rough: Terrain) -> None:
    x, y = _interior_points(rough, 200, seed=1)
    h = 1e-6
    fd_x = (rough.height(x + h, y) - rough.height(x - h, y)) / (2 * h)
    fd_y = (rough.height(x, y + h) - rough.height(x, y - h)) / (2 * h)
    hx, hy = rough.gradient(x, y)
    scale = max(np.abs(fd_x).max(), np.abs(fd_y).max())
    np.testing.assert_allclose(hx, fd_x, rtol=1e-5, atol=1e-5 * scale)
    np.testing.assert_allclose(hy, fd_y, rtol=1e-5, atol=1e-5 * scale)


def test_normal_is_unit_upward_and_matches_finite_differences(rough: Terrain) -> None:
    x, y = _interior_points(rough, 200, seed=2)
    h = 1e-6
    fd_x = (rough.height(x + h, y) - rough.height(x - h, y)) / (2 * h)
    fd_y = (rough.height(x, y + h) - rough.height(x, y - h)) / (2 * h)
    expected = np.stack([-fd_x, -fd_y, np.ones_like(x)], axis=-1)
    expected /= np.linalg.norm(expected, axis=-1, keepdims=True)
    normal = rough.normal(x, y)
    np.testing.assert_allclose(np.linalg.norm(normal, axis=-1), 1.0, rtol=1e-14)
    assert np.all(normal[:, 2] > 0)
    np.testing.assert_allclose(normal, expected, rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(Terrain.flat().normal(0.0, 0.0), [0.0, 0.0, 1.0])


@pytest.mark.parametrize("resolution", [8, 64, 300])
def test_evaluation_equals_scipys_spline(resolution: int) -> None:
    """gripwalk evaluates the interpolating bicubic spline itself (its cost does not grow
    with the grid): it must equal scipy's evaluation of the same spline."""
    from scipy.interpolate import RectBivariateSpline

    terrain = Terrain.fractal(seed=5, resolution=resolution)
    reference = RectBivariateSpline(terrain.x, terrain.y, terrain.heights, kx=3, ky=3, s=0)
    x0, x1, y0, y1 = terrain.extent
    rng = np.random.default_rng(4)
    x = np.concatenate(([x0, x1, terrain.x[3]], rng.uniform(x0, x1, 500)))
    y = np.concatenate(([y0, y1, terrain.y[2]], rng.uniform(y0, y1, 500)))
    np.testing.assert_allclose(terrain.height(x, y), reference.ev(x, y), rtol=0, atol=1e-13)
    hx, hy = terrain.gradient(x, y)
    np.testing.assert_allclose(hx, reference.ev(x, y, dx=1), rtol=0, atol=1e-11)
    np.testing.assert_allclose(hy, reference.ev(x, y, dy=1), rtol=0, atol=1e-11)
    assert isinstance(terrain.height(0.1, 0.0), float)


def test_ceiling_bounds_the_height_from_above() -> None:
    for seed, hurst, resolution in [(0, 0.8, 128), (1, 0.3, 64), (2, 0.5, 257)]:
        terrain = Terrain.fractal(seed=seed, hurst=hurst, resolution=resolution)
        x0, x1, y0, y1 = terrain.extent
        rng = np.random.default_rng(seed)
        x, y = rng.uniform(x0, x1, 20000), rng.uniform(y0, y1, 20000)
        ceiling = terrain.ceiling(x, y)
        assert np.all(ceiling >= terrain.height(x, y))
        assert np.all(ceiling <= terrain.heights.max() + np.ptp(terrain.heights))


@pytest.mark.parametrize(("nx", "ny"), [(64, 64), (33, 90), (8, 8)])
def test_hull_levels_hold_the_largest_entry_of_each_block(nx: int, ny: int) -> None:
    x, y = np.linspace(0.0, 1.0, nx), np.linspace(0.0, 0.5, ny)
    rng = np.random.default_rng(nx * ny)
    terrain = Terrain(x, y, rng.normal(0.0, 0.01, (nx, ny)))
    table, levels = terrain.hull_top, terrain.hull_levels
    assert levels[-1].shape == (1, 1) and levels[-1][0, 0] == terrain.top
    for k, level in enumerate(levels):
        b = 2 ** (k + 1)  # each entry: the largest of a b x b block of the table
        expected = [
            [table[i : i + b, j : j + b].max() for j in range(0, table.shape[1], b)]
            for i in range(0, table.shape[0], b)
        ]
        np.testing.assert_array_equal(level, expected)
        assert not level.flags.writeable
    assert terrain.hull_levels[0] is not levels[0]  # views of the one pyramid made
    assert np.shares_memory(terrain.hull_levels[0], levels[0])


def test_contains(rough: Terrain) -> None:
    x0, x1, y0, y1 = rough.extent
    inside = rough.contains([x0, x1, 0.1, x1 + 1e-9, 0.1], [y0, y1, 0.0, 0.0, math.nan])
    np.testing.assert_array_equal(inside, [True, True, True, False, False])


@pytest.mark.parametrize("query", ["height", "gradient", "normal"])
def test_point_outside_extent_raises(rough: Terrain, query: str) -> None:
    with pytest.raises(
        ConfigurationError,
        match=r"point \(x, y\) = \(0\.8, 0\) lies outside the terrain extent "
        r"x in \[-0\.5, 0\.7\], y in \[-0\.6, 0\.6\]; enlarge terrain size",
    ):
        getattr(rough, query)(np.array([0.1, 0.8]), 0.0)


# ----------------------------------------------------------------------- mesh
@pytest.mark.parametrize("step", [1, 2, 5])
def test_mesh_counts_heights_and_upward_faces(rough: Terrain, step: int) -> None:
    vertices, faces = rough.mesh(step=step)
    kept = len(range(0, 64, step)) + (63 % step != 0)
    assert vertices.shape == (kept * kept, 3)
    assert faces.shape == (2 * (kept - 1) ** 2, 3) and faces.dtype.kind == "i"
    assert faces.min() == 0 and faces.max() == kept * kept - 1
    # Vertex z equals the node height at the vertex's grid coordinates.
    ix = np.searchsorted(rough.x, vertices[:, 0])
    iy = np.searchsorted(rough.y, vertices[:, 1])
    np.testing.assert_array_equal(rough.x[ix], vertices[:, 0])
    np.testing.assert_array_equal(vertices[:, 2], rough.heights[ix, iy])
    # The mesh covers the whole extent.
    x0, x1, y0, y1 = rough.extent
    assert (vertices[:, 0].min(), vertices[:, 0].max()) == (x0, x1)
    assert (vertices[:, 1].min(), vertices[:, 1].max()) == (y0, y1)
    a, b, c = (vertices[faces[:, i]] for i in range(3))
    assert np.all(np.cross(b - a, c - a)[:, 2] > 0), "faces must be counter-clockwise from above"


# ----------------------------------------------------------------- validation
@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"roughness": -0.01}, r"roughness must be a finite number >= 0 \[m\], got -0\.01"),
        ({"roughness": math.inf}, r"roughness must be a finite number >= 0 \[m\], got inf"),
        ({"roughness": math.nan}, r"roughness must be .* got nan"),
        ({"hurst": 0.0}, r"hurst must be a finite number in \(0, 1\), got 0\.0"),
        ({"hurst": 1.0}, r"hurst must be a finite number in \(0, 1\), got 1\.0"),
        ({"resolution": 7}, r"resolution must be an integer >= 8, got 7"),
        ({"resolution": 64.0}, r"resolution must be an integer >= 8, got 64\.0"),
        ({"seed": -1}, r"seed must be an integer >= 0, got -1"),
        ({"seed": 1.5}, r"seed must be an integer >= 0, got 1\.5"),
        ({"size": (1.0, 0.0)}, r"size must be two finite numbers > 0 \[m\], got \(1\.0, 0\.0\)"),
        ({"size": (1.0,)}, r"size must be two finite numbers > 0 \[m\]"),
        (
            {"center": (0.0, math.nan)},
            r"center must be two finite numbers \[m\], got \(0\.0, nan\)",
        ),
    ],
)
def test_fractal_invalid_parameter_raises(kwargs: dict, match: str) -> None:
    with pytest.raises(ConfigurationError, match=match):
        Terrain.fractal(**kwargs)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"height": math.nan}, r"height must be a finite number \[m\], got nan"),
        ({"resolution": 3}, r"resolution must be an integer >= 4, got 3"),
        ({"size": (-1.0, 1.0)}, r"size must be two finite numbers > 0 \[m\]"),
    ],
)
def test_flat_invalid_parameter_raises(kwargs: dict, match: str) -> None:
    with pytest.raises(ConfigurationError, match=match):
        Terrain.flat(**kwargs)


_X5 = np.linspace(0.0, 1.0, 5)


@pytest.mark.parametrize(
    ("x", "heights", "match"),
    [
        (np.linspace(0.0, 1.0, 3), np.zeros((3, 5)), r"x must have >= 4 nodes, got 3"),
        (_X5[::-1], np.zeros((5, 5)), r"x must be strictly increasing"),
        ([0.0, 0.1, 0.2, 0.3, 0.5], np.zeros((5, 5)), r"x must be uniformly spaced"),
        (np.zeros((5, 2)), np.zeros((5, 5)), r"x must be a 1-D array, got shape \(5, 2\)"),
        ([0.0, 0.25, math.nan, 0.75, 1.0], np.zeros((5, 5)), r"x must be finite"),
        (_X5, np.zeros((5, 4)), r"heights must have shape \(len\(x\), len\(y\)\) = \(5, 5\)"),
        (_X5, np.full((5, 5), math.inf), r"heights must be finite"),
        (_X5, [[0.0, 1.0], [2.0]], r"heights must be an array of numbers"),
    ],
)
def test_constructor_invalid_input_raises(x: object, heights: object, match: str) -> None:
    with pytest.raises(ConfigurationError, match=match):
        Terrain(x, _X5, heights)


def test_mesh_invalid_step_raises(rough: Terrain) -> None:
    with pytest.raises(ConfigurationError, match=r"step must be an integer >= 1, got 0"):
        rough.mesh(step=0)


# ------------------------------------------------------------------- property
@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(min_value=0, max_value=2**63),
    roughness=st.floats(min_value=1e-9, max_value=10.0),
    hurst=st.floats(min_value=0.01, max_value=0.99),
    resolution=st.integers(min_value=8, max_value=48),
)
def test_fractal_property_finite_with_exact_rms(
    seed: int, roughness: float, hurst: float, resolution: int
) -> None:
    terrain = Terrain.fractal(seed=seed, roughness=roughness, hurst=hurst, resolution=resolution)
    assert terrain.heights.shape == (resolution, resolution)
    assert np.all(np.isfinite(terrain.heights))
    assert terrain.roughness_rms == pytest.approx(roughness, rel=1e-9)


_INVALID = st.one_of(
    st.tuples(st.just("seed"), st.integers(max_value=-1) | st.floats() | st.booleans()),
    st.tuples(
        st.just("roughness"),
        st.floats(max_value=-1e-300) | st.sampled_from([math.inf, math.nan, "0.01", None]),
    ),
    st.tuples(
        st.just("hurst"),
        st.floats(max_value=0.0) | st.floats(min_value=1.0) | st.just(math.nan),
    ),
    st.tuples(
        st.just("resolution"),
        st.integers(max_value=7) | st.floats(min_value=8, max_value=64) | st.just("64"),
    ),
    st.tuples(
        st.just("size"),
        st.tuples(st.floats(max_value=0.0), st.floats(min_value=0.1, max_value=2.0))
        | st.just((1.0, 1.0, 1.0))
        | st.just(1.0),
    ),
    st.tuples(st.just("center"), st.tuples(st.just(0.0), st.sampled_from([math.nan, math.inf]))),
)


@settings(max_examples=80, deadline=None)
@given(invalid=_INVALID)
def test_fractal_property_invalid_raises_configuration_error(invalid: tuple) -> None:
    name, value = invalid
    kwargs = {"resolution": 8, name: value}  # small grid: fast when a check is missing
    with pytest.raises(ConfigurationError, match=name):
        Terrain.fractal(**kwargs)


@pytest.mark.parametrize("seed", [0, 3])
def test_below_ceiling_never_misses_a_point_under_the_ground(seed):
    """The loop's fast test (convex hull of the B-spline coefficients) is sound: every
    point just under the surface is flagged; points far above and off the terrain are not."""
    terrain = Terrain.fractal(seed=seed)
    rng = np.random.default_rng(seed)
    x0, x1, y0, y1 = terrain.extent
    x, y = rng.uniform(x0, x1, 3000), rng.uniform(y0, y1, 3000)
    h = terrain.height(x, y)
    for depth in (1e-12, 1e-3):
        assert all(terrain.below_ceiling(a, b, c - depth) for a, b, c in zip(x, y, h, strict=True))
    assert not any(terrain.below_ceiling(a, b, c + 0.2) for a, b, c in zip(x, y, h, strict=True))
    assert not terrain.below_ceiling(x1 + 0.01, 0.0, -1.0)
    # the scalar test is the vectorised bound, point by point
    z = h + rng.uniform(-0.01, 0.01, h.size)
    bound = terrain.ceiling(x, y)
    assert [terrain.below_ceiling(a, b, c) for a, b, c in zip(x, y, z, strict=True)] == list(
        z < bound
    )


def test_surface_agrees_with_height_and_normal():
    terrain = Terrain.fractal(seed=5)
    rng = np.random.default_rng(2)
    x0, x1, y0, y1 = terrain.extent
    x, y = rng.uniform(x0, x1, 200), rng.uniform(y0, y1, 200)
    height, normal = terrain.surface(x, y)
    np.testing.assert_allclose(height, terrain.height(x, y), rtol=0, atol=1e-15)
    np.testing.assert_allclose(normal, terrain.normal(x, y), rtol=0, atol=1e-15)
    height, normal = terrain.surface([x1 + 1.0], [0.0])
    assert height[0] == -np.inf and normal.tolist() == [[0.0, 0.0, 1.0]]


def test_surface_of_many_points_is_the_one_by_one_surface_bit_for_bit(monkeypatch):
    """Above SURFACE_LOOP_BELOW points (a robot's spheres) it evaluates them as arrays:
    the same numbers as point by point, those off the extent too."""
    from gripwalk.world import terrain as terrain_module

    terrain = Terrain.fractal(seed=5)
    rng = np.random.default_rng(3)
    x0, x1, y0, y1 = terrain.extent
    x, y = rng.uniform(x0 - 0.1, x1 + 0.1, 300), rng.uniform(y0 - 0.1, y1 + 0.1, 300)
    assert x.size > terrain_module.SURFACE_LOOP_BELOW
    many = terrain.surface(x, y)
    monkeypatch.setattr(terrain_module, "SURFACE_LOOP_BELOW", 10**9)
    one_by_one = terrain.surface(x, y)
    assert np.isinf(one_by_one[0]).any()  # some off the extent
    for a, b in zip(many, one_by_one, strict=True):
        np.testing.assert_array_equal(a, b)


def test_depth_below_is_the_height_less_z_on_the_terrain_and_minus_inf_off_it():
    """On a tilted plane (its bicubic spline is the plane, h = 0.02 + 0.3 x - 0.2 y,
    and extrapolates it): a point under the ground is h - z below it, on the extent's
    edges too; a point off the extent (just beyond an edge, on each side, or at a NaN
    coordinate) is off the terrain however deep below the plane's extension (-inf, not
    the spline's extrapolation); one far above the ground is -inf (surely above)."""
    x, y = np.linspace(-0.5, 0.5, 11), np.linspace(-0.4, 0.4, 9)
    terrain = Terrain(x, y, 0.02 + 0.3 * x[:, None] - 0.2 * y[None, :])

    def plane(px, py):
        return 0.02 + 0.3 * np.asarray(px) - 0.2 * np.asarray(py)

    px = np.array([0.13, -0.5, 0.5, 0.5, -0.5, 0.21])
    py = np.array([0.07, -0.4, 0.4, -0.4, 0.4, -0.33])
    dz = np.array([0.01, 0.002, 0.3, 1e-6, 0.05, -0.004])  # below the ground (< 0: above)
    depth = terrain.depth_below(px, py, plane(px, py) - dz)
    np.testing.assert_allclose(depth, dz, rtol=0, atol=1e-12)
    ox = np.array([0.5 + 1e-9, -0.5 - 1e-9, 0.2, 0.2, 0.9, math.nan, 0.1])
    oy = np.array([0.1, 0.1, 0.4 + 1e-9, -0.4 - 1e-9, 0.5, 0.0, math.nan])
    off = terrain.depth_below(ox, oy, np.full(ox.size, -5.0))
    assert off.tolist() == [-math.inf] * ox.size
    assert terrain.depth_below(0.13, 0.07, plane(0.13, 0.07) + 0.5) == -math.inf
    grid = terrain.depth_below(ox[:4, None], oy[None, :4], -5.0)  # broadcast: a 4 x 4 grid
    inside = terrain.contains(ox[:4, None], oy[None, :4])
    assert inside.any() and not inside.all()
    np.testing.assert_allclose(
        grid[inside], plane(*np.broadcast_arrays(ox[:4, None], oy[None, :4]))[inside] + 5.0
    )
    assert np.all(grid[~inside] == -math.inf)


@pytest.mark.parametrize("resolution", [8, 64, 300])
def test_one_point_equals_the_vectorised_evaluation(resolution: int) -> None:
    """height, gradient and normal of one point (two floats), or of a few points, are
    evaluated in plain floats: the same numbers as the vectorised path of many points,
    bit for bit for the height and slopes (the same operations in the same order), and
    the normal to rounding; at random points, the nodes, the extent's corners and edges."""
    terrain = Terrain.fractal(seed=7, resolution=resolution)
    x0, x1, y0, y1 = terrain.extent
    rng = np.random.default_rng(resolution)
    x = np.concatenate((rng.uniform(x0, x1, 300), terrain.x[[0, 1, 3, -4, -1]], [x0, x1, x1]))
    y = np.concatenate((rng.uniform(y0, y1, 300), terrain.y[[0, 2, 4, -3, -1]], [y1, y0, y1]))
    heights = terrain.height(x, y)
    hx, hy = terrain.gradient(x, y)
    normals = terrain.normal(x, y)
    for i, (px, py) in enumerate(zip(x.tolist(), y.tolist(), strict=True)):
        for point in ((px, py), (np.float64(px), np.float64(py))):
            height = terrain.height(*point)
            assert type(height) is float and height == heights[i]
            slopes = terrain.gradient(*point)
            assert all(type(s) is float for s in slopes) and slopes == (hx[i], hy[i])
            normal = terrain.normal(*point)
            assert normal.shape == (3,) and normal.dtype == np.float64
            np.testing.assert_allclose(normal, normals[i], rtol=0, atol=1e-15)
    # a few points (up to 16) are evaluated one by one too: the same numbers
    for start, count in ((0, 1), (5, 4), (300, 8), (40, 16)):
        part = slice(start, start + count)
        np.testing.assert_array_equal(terrain.height(x[part], y[part]), heights[part])
        few = terrain.gradient(x[part], y[part])
        np.testing.assert_array_equal(few[0], hx[part])
        np.testing.assert_array_equal(few[1], hy[part])
        np.testing.assert_allclose(terrain.normal(x[part], y[part]), normals[part], atol=1e-15)
    grid = terrain.height(x[:16].reshape(4, 4), y[:16].reshape(4, 4))
    np.testing.assert_array_equal(grid, heights[:16].reshape(4, 4))
    assert terrain.height(x[:0], y[:0]).shape == (0,)
    flat = Terrain.flat(height=0.25)
    assert flat.height(0.1, 0.2) == flat.height(np.array([0.1]), np.array([0.2]))[0]
    assert flat.height(0.1, 0.2) == pytest.approx(0.25, abs=1e-15)
    np.testing.assert_array_equal(flat.normal(0.1, 0.2), flat.normal([0.1], [0.2])[0])


@pytest.mark.parametrize("query", ["height", "gradient", "normal"])
@pytest.mark.parametrize("point", [(0.8, 0.0), (0.1, math.nan), (np.float64(0.8), 0.0)])
def test_one_point_outside_extent_raises(rough: Terrain, query: str, point: tuple) -> None:
    with pytest.raises(ConfigurationError, match=r"lies outside the terrain extent"):
        getattr(rough, query)(*point)


def test_spline_is_the_evaluated_one_and_read_only():
    terrain = Terrain.fractal(seed=1)
    tx, ty, coef = terrain.spline
    assert coef.shape == (tx.size - 4, ty.size - 4)
    x, y = 0.013, -0.021
    reference = RectBivariateSpline(terrain.x, terrain.y, terrain.heights, kx=3, ky=3, s=0)
    assert terrain.height(x, y) == pytest.approx(float(reference(x, y)[0, 0]), abs=1e-15)
    with pytest.raises(ValueError):
        coef[0, 0] = 1.0


def test_a_scenarios_synthetic_terrain_is_made_once_per_parameters() -> None:
    """make_terrain keeps a scenario's fractal (a Terrain is immutable): the same
    parameters give the same object, equal bit for bit to a fresh synthesis; other
    parameters give another terrain, roughness 0 the flat one."""
    from gripwalk.engine.assembly import make_terrain
    from gripwalk.scenario import Scenario

    scenario = Scenario(seed=11, terrain_resolution=48, terrain_size=(1.0, 0.9))
    terrain = make_terrain(scenario)
    assert make_terrain(scenario.replace()) is terrain
    fresh = Terrain.fractal(seed=11, roughness=0.01, hurst=0.8, size=(1.0, 0.9), resolution=48)
    np.testing.assert_array_equal(terrain.heights, fresh.heights)
    for mine, theirs in zip(terrain.spline, fresh.spline, strict=True):
        np.testing.assert_array_equal(mine, theirs)
    assert terrain.extent == fresh.extent and terrain.seed == 11
    other = make_terrain(scenario.replace(seed=12))
    assert other is not terrain and not np.array_equal(other.heights, terrain.heights)
    rougher = make_terrain(scenario.replace(terrain_roughness=0.02))
    np.testing.assert_allclose(rougher.heights, 2.0 * terrain.heights, rtol=1e-12, atol=0)
    flat = make_terrain(scenario.replace(terrain_roughness=0.0))
    np.testing.assert_array_equal(flat.heights, Terrain.flat(size=(1.0, 0.9)).heights)
