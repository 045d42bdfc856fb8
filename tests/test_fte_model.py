"""The FTE truss against its specification (shared/specs/fte-truss.md)."""

import math

import numpy as np
import pytest
import scipy.linalg

from frfdd.errors import ModelError
from frfdd.structures import fte

SPEC_FREQUENCIES_HZ = np.array([8.031, 8.132, 11.356, 25.757, 25.790, 33.640])


def _frequencies(model, n=12):
    system = model.assemble()
    omega2 = scipy.linalg.eigh(system.K.toarray(), system.M.toarray(), eigvals_only=True, subset_by_index=(0, n - 1))
    return np.sqrt(omega2) / (2 * np.pi)


def test_spec_check_initial_frequencies_to_0p01_percent():
    freqs = _frequencies(fte.build())
    np.testing.assert_allclose(freqs[:6], SPEC_FREQUENCIES_HZ, rtol=1e-4)


def test_eleven_modes_in_the_test_band_for_initial_and_as_built():
    for params in (fte.INITIAL, fte.AS_BUILT):
        freqs = _frequencies(fte.build(params), n=14)
        lines = fte.frequency_lines()
        assert np.count_nonzero((freqs >= lines[0]) & (freqs <= lines[-1])) == 11


def test_counts_dofs_diagonals_configurations():
    model = fte.build()
    system = model.assemble()
    assert system.n_dof == 192
    assert {n for n, _ in system.dofs} == {10 * level + c + 1 for level in range(1, 9) for c in range(4)}
    assert len(model.group("diagonal")) == 32
    assert len(model.group("longeron")) == 32 and len(model.group("batten")) == 32
    states = fte.damage_states()
    assert len(states) == 113
    counts = {}
    for state in states:
        counts[state.category] = counts.get(state.category, 0) + 1
    assert counts == {"undamaged": 1, "50%": 32, "100%": 32, "double": 48}
    assert len({s.label for s in states}) == 113


def test_back_to_back_k_pattern_of_diagonal_ends():
    ends = {}
    for name in fte.diagonal_names():
        for node in fte.diagonal_ends(name):
            ends[node] = ends.get(node, 0) + 1
    for level in range(1, 8):
        four = (1, 3) if level % 2 == 1 else (0, 2)
        for corner in range(4):
            expected = 4 if corner in four else 0
            assert ends.get(fte.node_id(level, corner), 0) == expected, (level, corner)


def test_half_area_diagonal_section():
    inner = fte.half_area_diameter()
    assert inner == pytest.approx(16.1855e-3, abs=5e-8)
    area = math.pi / 4 * (fte.DIAGONAL_OD**2 - inner**2)
    full = math.pi / 4 * (fte.DIAGONAL_OD**2 - fte.DIAGONAL_ID**2)
    assert area == pytest.approx(full / 2, rel=1e-12)


def test_removed_diagonal_takes_its_end_masses():
    full = fte.build().assemble()
    removed = fte.build(damage=fte.Damage(removed=("D3F1",), label="D3F1", category="100%")).assemble()
    diag_mass = 1200.0 * math.pi / 4 * (fte.DIAGONAL_OD**2 - fte.DIAGONAL_ID**2)  # kg per m of diagonal
    # Total translational mass in x: diagonal mass of the flexible part plus two end masses (0.06 kg each).
    ones = np.zeros(192)
    ones[[i for i, (_, c) in enumerate(full.dofs) if c == "ux"]] = 1.0
    lost = ones @ (full.M - removed.M) @ ones
    lower, upper = fte.diagonal_ends("D3F1")
    model = fte.build()
    length = np.linalg.norm(model.coords(upper) - model.coords(lower))
    flexible = length - 2 * fte.INITIAL.d_K  # both ends at vertical-plate joints
    assert lost == pytest.approx(diag_mass * flexible + 2 * 0.06, rel=1e-9)


def test_damage_lowers_frequencies_and_unknown_member_is_refused():
    base = _frequencies(fte.build(), n=6)
    damaged = _frequencies(fte.build(damage=fte.Damage(removed=("D1F0", "D1F1"), label="x", category="double")), n=6)
    assert np.all(damaged <= base * (1 + 1e-9)) and np.any(damaged < base * 0.999)
    with pytest.raises(ModelError, match="D9F0"):
        fte.build(damage=fte.Damage(removed=("D9F0",)))  # no bay 9 in the 8-bay truss
    with pytest.raises(ModelError, match="D1F7"):
        fte.Damage(removed=("D1F7",))


def test_parametric_n_bay_truss():
    """The scale benchmarks' N-bay truss: 24 DOFs per level, 1 + 14 N configurations."""
    for n in (2, 8, 12):
        system = fte.build(n_bays=n).assemble()
        assert system.n_dof == 24 * n
        assert len(fte.damage_states(n)) == 1 + 14 * n
    np.testing.assert_allclose(_frequencies(fte.build(n_bays=8))[:6], SPEC_FREQUENCIES_HZ, rtol=1e-4)


def test_flexible_base_softens_and_adds_dofs():
    clamped = fte.build(fte.AS_BUILT)
    flexible = fte.build(fte.AS_BUILT, base=fte.FlexibleBase())
    assert flexible.assemble().n_dof == 192 + 24
    assert _frequencies(flexible, 3)[0] < _frequencies(clamped, 3)[0]


def test_parameters_by_mapping_and_unknown_name():
    model = fte.build({"E_L": 50e9})
    assert model.elements[model.element_id("L1C0")].material.E == 50e9
    with pytest.raises(ModelError, match="E_X"):
        fte.build({"E_X": 1.0})


def test_members_are_the_beams_build_adds_and_the_skeleton_is_the_rest():
    damage = fte.Damage(removed=("D2F1",), half_area=("D3F0",))
    params = fte.AS_BUILT
    model = fte.build(params, damage)
    beams = [e for e in model.elements.values() if e.name[0] in "LBD" and ":" not in e.name]
    members = fte.members(params, damage)
    assert [m.name for m in members] == [b.name for b in beams]
    for member, beam in zip(members, beams):
        assert (member.n1, member.n2, member.arms(params)) == (beam.n1, beam.n2, beam.arms)
        assert member.material == beam.material and member.section == beam.section
        assert set(member.tags) == beam.tags and member.kind in member.tags
    assert [m.kind for m in members].count("diagonal") == 31
    skeleton = fte.build(params, damage, beams=False)
    assert not {e.name for e in skeleton.elements.values()} & {m.name for m in members}
    assert len(skeleton.elements) == len(model.elements) - len(members)
    full, rest = model.assemble(), skeleton.assemble()
    assert full.labels == rest.labels
    names = {m.name for m in members}
    parts = [(eid, *b.matrices(model.coordinates)) for eid, b in model.elements.items() if b.name in names]
    K_beams, M_beams = model.assemble_parts(parts)
    assert abs(rest.K + K_beams - full.K).max() <= 1e-13 * abs(full.K).max()
    assert abs(rest.M + M_beams - full.M).max() <= 1e-13 * abs(full.M).max()


def test_area_loss_generalises_half_area_and_is_checked():
    """A diagonal's area loss of 0.5 is the half-area case exactly; other losses sit between; bad ones refused."""
    half = fte.build(damage=fte.Damage(half_area=("D3F1",), label="D3F1-50")).assemble()
    loss = fte.build(damage=fte.Damage(area_loss=(("D3F1", 0.5),), label="D3F1-50")).assemble()
    assert abs(half.K - loss.K).max() == 0.0 and abs(half.M - loss.M).max() == 0.0
    intact = fte.build().assemble()
    mild = fte.build(damage=fte.Damage(area_loss=(("D3F1", 0.25),), label="D3F1-25")).assemble()
    assert 0.0 < abs(mild.M - intact.M).max() < abs(half.M - intact.M).max()
    assert fte.Damage(area_loss=(("D3F1", 0.25),)).area_fraction("D3F1") == 0.75
    for bad in [(("D3F1", 0.0),), (("D3F1", 1.0),), (("D3F1", True),), (("D9F9", 0.3),)]:
        with pytest.raises(ModelError):
            fte.Damage(area_loss=bad)
    with pytest.raises(ModelError, match="more than once"):
        fte.Damage(half_area=("D3F1",), area_loss=(("D3F1", 0.3),))
