"""Properties of the 6-DOF model (Eqs. 1-9) over random states."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from app.sim.model import VehicleModel
from app.sim.params import PAPER_REMUS, PRESTERO_REMUS
from app.sim.plant import Plant

MODELS = {p.name: VehicleModel(p) for p in (PAPER_REMUS, PRESTERO_REMUS)}
angles = st.floats(-np.pi, np.pi)
pitches = st.floats(-1.4, 1.4)
speeds = st.lists(st.floats(-15, 15), min_size=6, max_size=6).map(np.array)


@settings(max_examples=200, deadline=None)
@given(phi=angles, theta=pitches, psi=angles)
def test_J1_is_orthonormal(phi, theta, psi):
    J1 = MODELS["paper"].J(np.array([0, 0, 0, phi, theta, psi]))[:3, :3]
    assert np.allclose(J1.T @ J1, np.eye(3), atol=1e-12), f"J1'J1 - I = {np.abs(J1.T @ J1 - np.eye(3)).max():.2e}"
    assert np.isclose(np.linalg.det(J1), 1.0), "J1 must be a proper rotation"


def test_M_is_symmetric_positive_definite():
    for name, model in MODELS.items():
        M = model.M
        assert np.allclose(M, M.T), name
        assert np.linalg.eigvalsh(M).min() > 0, f"{name}: M has eigenvalue {np.linalg.eigvalsh(M).min()}"


@settings(max_examples=200, deadline=None)
@given(nu=speeds)
def test_coriolis_is_skew_and_damping_dissipates(nu):
    for name, model in MODELS.items():
        C, D = model.C(nu), model.D(nu)
        assert np.allclose(C, -C.T, atol=1e-9), f"{name}: C(nu) not skew, max |C + C'| = {np.abs(C + C.T).max():.2e}"
        assert nu @ D @ nu >= 0.0, f"{name}: damping adds energy, nu'D nu = {nu @ D @ nu}"


def test_unforced_undamped_plant_keeps_kinetic_energy():
    """With D = 0 the only velocity terms are C(nu) nu, which do no work: 1/2 nu'M nu is constant."""
    from dataclasses import replace

    fields = ("X_u", "Y_v", "Z_w", "K_p", "M_q", "N_r", "X_uu", "Y_vv", "Z_ww", "K_pp", "M_qq", "N_rr")
    model = VehicleModel(replace(PAPER_REMUS, **{f: 0.0 for f in fields}))
    nu0 = np.array([2.0, -1.0, 0.5, 0.3, -0.2, 0.4])
    plant = Plant(model, T=0.01, substeps=8, x0=np.r_[np.zeros(6), nu0])
    energy = lambda nu: 0.5 * nu @ model.M @ nu
    e0 = energy(nu0)
    for _ in range(500):
        plant.step(np.zeros(6), np.zeros(6))
    drift = abs(energy(plant.nu) - e0) / e0
    assert drift < 1e-6, f"kinetic energy drifted by {drift:.2e} (relative) over 5 s"


def test_damping_removes_energy_along_a_run():
    model = MODELS["paper"]
    plant = Plant(model, T=0.01, substeps=16, x0=np.r_[np.zeros(6), [3.0, 2.0, -1.0, 0.5, 0.2, -0.3]])
    energies = []
    for _ in range(200):
        plant.step(np.zeros(6), np.zeros(6))
        energies.append(0.5 * plant.nu @ model.M @ plant.nu)
    assert np.all(np.diff(energies) <= 1e-12), "unforced damped plant gained energy"
