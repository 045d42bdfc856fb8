"""Bad arguments of the public functions: each gives an FrfddError that names the input and what is valid."""

from __future__ import annotations

import numpy as np
import pytest

import frfdd as fd
from frfdd.errors import FrfddError
from frfdd.fe import Material, Section
from frfdd.structures import beams


@pytest.fixture(scope="module")
def tip():
    return beams.cantilever(length=1.0, n_elements=4).assemble()


CASES = [
    ("frf-no-inputs", lambda s: fd.frf(s, [10.0], inputs=[], outputs="4:uy"), "inputs is empty"),
    ("frf-no-outputs", lambda s: fd.frf(s, [10.0], inputs="4:uy", outputs=[]), "outputs is empty"),
    ("frf-damping-number", lambda s: fd.frf(s, [10.0], "4:uy", "4:uy", damping=0.01), "ModalDamping(0.01)"),
    ("frf-quantity", lambda s: fd.frf(s, [10.0], "4:uy", "4:uy", quantity="velocity"), "quantity must be one of"),
    ("frf-freqs-text", lambda s: fd.frf(s, "abc", "4:uy", "4:uy"), "must be numbers (frequencies in Hz)"),
    ("frf-freqs-decreasing", lambda s: fd.frf(s, [20.0, 10.0], "4:uy", "4:uy"), "not strictly increasing"),
    ("frf-freqs-nan", lambda s: fd.frf(s, [np.nan], "4:uy", "4:uy"), "NaN or infinite"),
    ("frf-method", lambda s: fd.frf(s, [10.0], "4:uy", "4:uy", method="fast"), "method must be 'modal' or 'direct'"),
    ("frf-unknown-dof", lambda s: fd.frf(s, [10.0], "99:uy", "4:uy"), "99"),
    ("material-text-modulus", lambda s: Material(E="210e9", rho=7800.0), "E must be positive and finite"),
    ("material-negative-density", lambda s: Material(E=210e9, rho=-1.0), "rho must be positive"),
    ("material-poisson", lambda s: Material(E=210e9, rho=7800.0, nu=0.7), "nu must lie in (-1, 0.5)"),
    ("section-text-area", lambda s: Section(A="1", Iy=1.0, Iz=1.0, J=1.0), "A must be positive and finite"),
    ("section-bool", lambda s: Section(A=True, Iy=1.0, Iz=1.0, J=1.0), "A must be positive and finite"),
    ("modes-zero", lambda s: fd.modes(s, n=0), "n must be a positive integer"),
    ("modes-method", lambda s: fd.modes(s, method="qr"), "method must be 'auto', 'dense' or 'sparse'"),
    ("modes-fmax", lambda s: fd.modes(s, fmax=-1.0), "fmax must be a positive frequency in Hz"),
    ("antiresonance-band", lambda s: fd.antiresonances(s, "4:uy", "4:uy", fmin=10.0, fmax=5.0), "0 ≤ fmin < fmax"),
    ("damping-negative", lambda s: fd.ModalDamping(-0.01), "zeta must be non-negative"),
    ("damping-text", lambda s: fd.ModalDamping("high"), "zeta must be non-negative finite ratios (numbers)"),
    ("mac-rows", lambda s: fd.mac(np.ones((3, 1)), np.ones((4, 1))), "must share DOFs"),
]


@pytest.mark.parametrize("call, fragment", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_arguments_are_named(tip, call, fragment):
    with pytest.raises(FrfddError) as caught:
        call(tip)
    assert fragment in str(caught.value)
    assert isinstance(caught.value, ValueError)  # also what a caller catching ValueError expects
