"""The variant engine (frfdd.variants) on a structure that is not the truss, and on the truss.

The reference of every accuracy test is the directly assembled model (``Model.assemble`` with
the variant's element factors) and all its modes (a dense ``eigh``): no reduced basis.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from threadpoolctl import threadpool_limits

from frfdd.catalogue import Case, Change, TaggedModelCatalogue
from frfdd.dynamics import ModalDamping
from frfdd.errors import OptionError
from frfdd.fe import Material, Model, Section
from frfdd.measure.estimation import h1_estimate_sampled
from frfdd.measure.features import log_magnitude_features
from frfdd.variants import (
    UNDAMAGED_CASE,
    Remeasure,
    Scatter,
    Variability,
    VariantEngine,
    case_stream,
    remeasured_differences,
    variant_features,
)
from frfdd.variants.ladders import ladder_variants

STEEL = Material(E=210e9, rho=7850.0, nu=0.3)
COLUMN = Section(A=4e-3, Iy=2e-5, Iz=2e-5, J=1e-6)
BRACE_A = 3e-4


def braced_frame(storeys: int = 2) -> Model:
    """A one-bay 3-D frame, 4 × 3 m in plan, 3 m storeys: columns and floor beams, an X of rods on two faces per
    storey, floor masses, and base springs at the four column feet (tag ``base``)."""
    model = Model(name="braced frame")
    corners = [(0.0, 0.0), (4.0, 0.0), (4.0, 3.0), (0.0, 3.0)]
    for level in range(storeys + 1):
        for c, (x, y) in enumerate(corners):
            model.add_node(10 * level + c + 1, (x, y, 3.0 * level))
    for level in range(1, storeys + 1):
        for c in range(4):
            lower, upper = 10 * (level - 1) + c + 1, 10 * level + c + 1
            model.add_beam(lower, upper, STEEL, COLUMN, reference=(1.0, 0.0, 0.0), name=f"C{level}{c}",
                           tags=("column", f"storey{level}"))
            model.add_beam(upper, 10 * level + (c + 1) % 4 + 1, STEEL, COLUMN, reference=(0.0, 0.0, 1.0),
                           name=f"G{level}{c}", tags=("girder",))
            model.add_mass(upper, 400.0)
        for face, (a, b) in enumerate([(0, 1), (1, 2)]):
            n1, n2 = 10 * (level - 1) + a + 1, 10 * (level - 1) + b + 1
            model.add_rod(n1, n2 + 10, STEEL, BRACE_A, name=f"S{level}F{face}a", tags=("brace",))
            model.add_rod(n2, n1 + 10, STEEL, BRACE_A, name=f"S{level}F{face}b", tags=("brace",))
    for c in range(4):
        model.add_spring(c + 1, [5e8] * 3 + [5e7] * 3, name=f"base{c}", tags=("base",))
    return model


VARIABILITY = Variability((Scatter("brace", 0.1, per_element=True), Scatter("column", 0.03)), boundary="base",
                          boundary_range=(0.2, 5.0), modulus_std=0.005, damping_std=0.1, noise=0.01, n_avg=20)
OUTPUTS = ["21:ux", "21:uy", "23:ux", "23:uy", "11:ux", "13:uy"]
INPUTS = ["21:ux", "23:uy"]
LINES = np.linspace(2.0, 60.0, 120)


@pytest.fixture(scope="module")
def frame():
    model = braced_frame()
    cases = [UNDAMAGED_CASE, Case("S1F0a", "100%", (Change("S1F0a", 0.0, 0.0),)),
             Case("S2F1b@0.5", "50%", (Change("S2F1b", 0.5, 1.0),))]
    catalogue = TaggedModelCatalogue(model, cases)
    return catalogue, VariantEngine(catalogue, VARIABILITY, ModalDamping(0.02), LINES, OUTPUTS, INPUTS)


def _direct(catalogue: TaggedModelCatalogue, engine: VariantEngine, case: Case, draws, row: int) -> np.ndarray:
    """Accelerances of one variant from the directly assembled model and every mode."""
    model, parts = catalogue.model, engine.parts
    k_case, m_case = catalogue._factors(case)
    stiffness = {eid: k_case.get(eid, 1.0) * draws["modulus"][row] for eid in parts.rest_elements}
    for k, ids in enumerate(parts.factor_elements):
        stiffness.update({eid: k_case.get(eid, 1.0) * draws["modulus"][row] * draws["factors"][row, k] for eid in ids})
    stiffness.update({eid: draws["boundary"][row] for eid in parts.boundary_elements})
    system = model.assemble(stiffness_factors=stiffness, mass_factors=m_case)
    w2, phi = scipy.linalg.eigh(system.K.toarray(), system.M.toarray())
    zeta = 0.02 * draws["damping"][row, :w2.size]
    zeta = np.r_[zeta, np.full(w2.size - zeta.size, 0.02)]
    omega = 2 * np.pi * LINES
    o, i = system.dofs.indices(OUTPUTS), system.dofs.indices(INPUTS)
    denom = w2[None] - omega[:, None] ** 2 + 2j * zeta * np.sqrt(w2) * omega[:, None]
    return -(omega**2)[:, None, None] * np.einsum("om,im,fm->foi", phi[o], phi[i], 1 / denom)


@pytest.mark.parametrize("index", [0, 1, 2])
def test_frame_variants_match_the_directly_assembled_model(frame, index):
    """Every nuisance at once (10 % braces, 3 % columns, a support 0.2–5 ×, modulus, damping): the reduced
    basis against the direct solve with all modes, for the intact frame, a removed and a halved brace."""
    catalogue, engine = frame
    case = catalogue.cases[index]
    draws = engine.draw(4, np.random.default_rng(index))
    with threadpool_limits(1):
        fast = engine.noise_free(case, draws)
    for row in range(4):
        exact = _direct(catalogue, engine, case, draws, row)
        error = np.abs(np.log10(np.abs(fast[row])) - np.log10(np.abs(exact)))
        assert np.median(error) < 1e-4 and np.percentile(error, 95) < 1e-2 and np.percentile(error, 99) < 0.1, row


def test_frame_nominal_variant_is_the_exact_model_and_the_damage_is_seen(frame):
    catalogue, engine = frame
    nominal = engine.nominal(UNDAMAGED_CASE)
    exact = _direct(catalogue, engine, UNDAMAGED_CASE, engine.nominal_draws(), 0)
    error = np.abs(np.log10(np.abs(nominal)) - np.log10(np.abs(exact)))
    assert np.median(error) < 1e-5 and np.percentile(error, 99) < 3e-3 and error.max() < 1e-2
    removed = engine.nominal(catalogue.cases[1])
    assert np.median(np.abs(np.log10(np.abs(removed)) - np.log10(np.abs(nominal)))) > 20 * np.median(error)


def test_factors_resolve_per_element_shared_and_rest(frame):
    _, engine = frame
    parts = engine.parts
    assert parts.factor_names[:8] == ("S1F0a", "S1F0b", "S1F1a", "S1F1b", "S2F0a", "S2F0b", "S2F1a", "S2F1b")
    assert parts.factor_names[8] == "column" and len(parts.factor_elements[8]) == 8
    assert len(parts.rest_elements) == 8 and len(parts.boundary_elements) == 4  # girders; springs
    assert [k for _, k in parts.shape_elements] == [1] * 8  # one static shape per brace
    draws = engine.draw(20000, np.random.default_rng(1))
    assert abs(np.std(draws["factors"][:, 0]) - 0.1) < 0.005 and abs(np.std(draws["factors"][:, 8]) - 0.03) < 0.002
    logs = np.log(draws["boundary"])
    assert logs.min() >= np.log(0.2) and logs.max() <= np.log(5.0) and abs(logs.mean()) < 0.05


def test_log_uniform_groups_draw_within_their_range():
    v = Variability((Scatter("brace", distribution="log-uniform", low=0.5, high=2.0, per_element=True),))
    engine = VariantEngine(braced_frame(1), v, ModalDamping(0.02), LINES[:20], ["11:ux"], ["11:ux"])
    f = engine.draw(5000, np.random.default_rng(2))["factors"]
    assert f.min() >= 0.5 and f.max() <= 2.0 and abs(np.mean(np.log(f))) < 0.03


def test_h1_of_the_engine_has_the_test_distribution(frame):
    _, engine = frame
    H = engine.nominal(UNDAMAGED_CASE)
    ours = np.stack([engine.measure(H[None], np.random.default_rng(s))[0] for s in range(200)])
    ref = np.stack([h1_estimate_sampled(H, 20, engine.noise_std, np.random.default_rng(s))[0] for s in range(200)])
    ratio = np.std(np.abs(ours - H), axis=0) / np.std(np.abs(ref - H), axis=0)
    assert 0.9 < np.median(ratio) < 1.1
    rms = np.sqrt(np.mean(np.sum(np.abs(H) ** 2, axis=2), axis=0))
    np.testing.assert_allclose(engine.noise_std, 0.01 * rms, rtol=1e-12)


def test_variants_are_seeded_by_label_and_independent_of_chunking_and_workers(frame):
    catalogue, engine = frame
    pairs = {"dp": [(0, 0), (3, 1)]}
    one = variant_features(engine, catalogue.cases, [3, 2, 5], 9, pairs, n_jobs=1)
    two = variant_features(engine, catalogue.cases, [3, 2, 5], 9, pairs, n_jobs=2, cases_per_task=1)
    np.testing.assert_array_equal(one["dp"], two["dp"])
    assert one["dp"].shape == (10, 2 * LINES.size) and one["dp"].dtype == np.float32
    again = log_magnitude_features(engine.variants(catalogue.cases[1], 2, 9), pairs["dp"], dtype=np.float32)
    np.testing.assert_array_equal(again, one["dp"][3:5])
    rng = case_stream(9, catalogue.cases[1].label)
    composed = engine.measure(engine.noise_free(catalogue.cases[1], engine.draw(2, rng)), rng)
    np.testing.assert_array_equal(engine.variants(catalogue.cases[1], 2, 9), composed)
    with pytest.raises(OptionError, match="n_per_case"):
        variant_features(engine, catalogue.cases, [1, 2], 9, pairs)


def test_remeasured_pairs_keep_the_assembly_and_redraw_the_test(frame):
    """Pairs of one assembly differ by far less than pairs re-assembled between the tests; pair k does not
    depend on how many are drawn or on the workers."""
    _, engine = frame
    p = {"all": [(o, i) for o in range(len(OUTPUTS)) for i in range(len(INPUTS))]}
    same = remeasured_differences(engine, 120, seed=1, pairs=p)["all"]
    loose = remeasured_differences(engine, 120, seed=1, pairs=p, remeasure=Remeasure(
        ("factors", "boundary", "modulus", "damping", "noise")))["all"]
    assert np.median(np.abs(loose)) > 3 * np.median(np.abs(same))
    np.testing.assert_array_equal(remeasured_differences(engine, 50, seed=1, pairs=p, n_jobs=2)["all"], same[:50])
    assert Remeasure().kept == ("factors", "boundary")


def test_ladder_steps_lie_between_the_catalogue_levels(frame):
    """A 30 % stiffness loss of a brace: its mean features lie between the intact and the halved brace's."""
    catalogue, engine = frame
    pairs = [(o, i) for o in range(len(OUTPUTS)) for i in range(len(INPUTS))]
    (member, steps), = list(ladder_variants(engine, ["S2F1b"], [0.3, 0.5], 40, 4, pairs))
    intact = log_magnitude_features(engine.nominal(UNDAMAGED_CASE)[None], pairs)[0]
    half = log_magnitude_features(engine.nominal(catalogue.cases[2])[None], pairs)[0]
    d30, d50 = steps[0].mean(axis=0) - intact, steps[1].mean(axis=0) - intact
    direction = (half - intact) / np.linalg.norm(half - intact)
    assert member == "S2F1b" and steps.shape == (2, 40, len(pairs) * LINES.size)
    assert 0.2 < d30 @ direction / np.linalg.norm(half - intact) < 0.8 < d50 @ direction / np.linalg.norm(half - intact)


@pytest.mark.parametrize("kwargs, message", [
    ({"groups": (Scatter("nope", 0.1),)}, "variability group = 'nope' is neither an element name nor a tag"),
    ({"boundary": "girder"}, None),
    ({"groups": (Scatter("brace", 0.1), Scatter("brace", 0.2))}, "given more than once"),
])
def test_variability_is_checked_against_the_model(kwargs, message):
    if message is None:  # a boundary of beams is allowed (any stiff elements); it must just resolve
        VariantEngine(braced_frame(1), Variability(**kwargs), ModalDamping(0.02), LINES[:10], ["11:ux"], ["11:ux"])
        return
    with pytest.raises(OptionError, match=message):
        VariantEngine(braced_frame(1), Variability(**kwargs), ModalDamping(0.02), LINES[:10], ["11:ux"], ["11:ux"])


@pytest.mark.parametrize("make, message", [
    (lambda: Scatter("b", -0.1), r"Scatter\('b'\).std = -0.1: must be a finite number in \[0, 1\)"),
    (lambda: Scatter("b", distribution="uniform"), "valid values are \\['normal', 'log-uniform'\\]"),
    (lambda: Scatter("b", distribution="log-uniform", low=2.0, high=1.0), "must not exceed"),
    (lambda: Variability(boundary_range=(2.0, 1.0)), "boundary_range"),
    (lambda: Variability(noise=1.5), "Variability.noise = 1.5"),
    (lambda: Variability(n_avg=0), "Variability.n_avg = 0"),
    (lambda: Remeasure(("noise", "temperature")), "'temperature'"),
    (lambda: Remeasure(("modulus",)), "include 'noise'"),
    (lambda: VariantEngine(braced_frame(1), Variability(n_avg=1), ModalDamping(0.02), LINES[:5], ["11:ux"],
                           ["11:ux", "13:uy"]), "needs at least 2 averages"),
])
def test_bad_variability_values_are_refused_with_their_name(make, message):
    with pytest.raises(OptionError, match=message):
        make()
