"""Kinematics of the ball set with the outer ring fixed (docs/model.md section 2)."""

from __future__ import annotations

import math

import pytest

from groovewear.model import evaluate
from groovewear.model.kinematics import ball_mass, kinematics, passes
from groovewear.model.parameters import GRAVITY, MATERIALS, Params

# docs/model.md 2 / issue 2: 6000 rpm, alpha = 0, Si3N4 ball of paper B's bearing
ALPHA0 = Params().with_(bearing={"contact_angle": 0.0}, operating={"speed": 6000.0})


def test_reference_speeds_and_centrifugal_force() -> None:
    kin = kinematics(ALPHA0)
    assert kin.omega_c == pytest.approx(267.22, abs=0.005)
    assert kin.pass_frequency == pytest.approx(595.4, abs=0.05)
    assert kin.centrifugal_force == pytest.approx(0.6347, abs=0.00005)


def test_closed_forms_of_section_2() -> None:
    p = Params().with_(operating={"speed": 4321.0}, groove={"slip": 0.1})
    b = p.bearing
    kin = kinematics(p, drop=25e-6)
    omega_i = 2 * math.pi * 4321.0 / 60  # docs/model.md 2
    gamma = b.ball_diameter * math.cos(b.contact_angle) / b.pitch_diameter
    omega_c = omega_i * (1 - gamma) / 2
    m_b = MATERIALS["si3n4"].density * math.pi * b.ball_diameter**3 / 6
    assert kin.omega_i == pytest.approx(omega_i, rel=1e-12)
    assert kin.gamma == pytest.approx(gamma, rel=1e-12)
    assert kin.omega_c == pytest.approx(omega_c, rel=1e-12)
    assert kin.v_c == pytest.approx(omega_c * b.pitch_diameter / 2, rel=1e-12)
    assert kin.omega_b == pytest.approx(
        omega_i * b.pitch_diameter / (2 * b.ball_diameter) * (1 - gamma**2), rel=1e-12
    )
    assert kin.ball_mass == pytest.approx(m_b, rel=1e-12)
    assert ball_mass(b.ball_diameter, MATERIALS["si3n4"].density) == pytest.approx(m_b, rel=1e-12)
    assert kin.weight == pytest.approx(m_b * GRAVITY, rel=1e-12)
    assert kin.centrifugal_force == pytest.approx(
        m_b * omega_c**2 * b.pitch_diameter / 2, rel=1e-12
    )
    # in the groove: slip and the orbit radius larger by the drop
    assert kin.omega_cg == pytest.approx(0.9 * omega_c, rel=1e-12)
    assert kin.centrifugal_force_groove == pytest.approx(
        m_b * (0.9 * omega_c) ** 2 * (b.pitch_diameter / 2 + 25e-6), rel=1e-12
    )


@pytest.mark.parametrize("hours", [0.5, 3.0, 10.0])
def test_cycles_are_z_omega_c_t_over_two_pi(hours: float) -> None:
    p = ALPHA0.with_(operating={"duration": hours * 3600.0})
    kin = kinematics(p)
    expected = p.bearing.balls * kin.omega_c * hours * 3600.0 / (2 * math.pi)
    assert kin.cycles == pytest.approx(expected, rel=1e-12)
    assert float(passes(kin.pass_frequency, hours * 3600.0)) == pytest.approx(expected, rel=1e-12)


def test_evaluate_reports_the_cycles_of_the_duration() -> None:
    p = Params().with_(
        operating={"duration": 2.0 * 3600.0}, numerics={"layers": 4, "cage_steps": 6}
    )
    omega_c = (
        2
        * math.pi
        * 6000
        / 60
        * (
            1
            - p.bearing.ball_diameter * math.cos(p.bearing.contact_angle) / p.bearing.pitch_diameter
        )
        / 2
    )
    result = evaluate(p)
    assert result.status == "ok"
    assert result.cycles == pytest.approx(14 * omega_c * 7200.0 / (2 * math.pi), rel=1e-12)
