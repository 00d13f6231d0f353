"""Tyre curves against published values: Burckhardt's peaks per surface, the Pacejka shape
factor E, and the HEV a,b,c curve's oddness (braking slip gives a braking force)."""

import pytest

from plant import tyre

# Burckhardt's surfaces (Kiencke & Nielsen): peak slip and peak friction.
PUBLISHED_PEAKS = {"dry": (0.17, 1.17), "wet": (0.131, 0.801), "snow": (0.06, 0.19)}


@pytest.mark.parametrize("surface", sorted(PUBLISHED_PEAKS))
def test_burckhardt_peaks_are_the_published_ones(surface):
    c1, c2, c3 = tyre.BURCKHARDT[surface]
    slip, mu = PUBLISHED_PEAKS[surface]
    peak = tyre.burckhardt_peak_slip(c1, c2, c3)
    assert peak == pytest.approx(slip, abs=0.002)
    assert tyre.burckhardt_mu(peak, c1, c2, c3) == pytest.approx(mu, abs=0.002)


def test_ice_saturates_at_0_05():
    assert tyre.burckhardt_mu(1.0, *tyre.BURCKHARDT["ice"]) == pytest.approx(0.05, abs=1e-6)


def test_pacejka_shape_factor_bends_the_curve():
    # B s = 1: sin(1.9 atan(1 - 0.97 (1 - pi/4))) = 0.955842 (E = 0 would give 0.9956).
    assert tyre.pacejka_mu(0.1, 10.0, 1.9, 1.0, 0.97) == pytest.approx(0.9558421, abs=1e-6)
    assert tyre.pacejka_mu(-0.1, 10.0, 1.9, 1.0, 0.97) == pytest.approx(-0.9558421, abs=1e-6)


@pytest.mark.parametrize("surface", sorted(tyre.HEV_ABC))
@pytest.mark.parametrize("slip", [0.05, 0.2, 1.0])
def test_hev_curve_is_odd(surface, slip):
    a, b, c = tyre.HEV_ABC[surface]
    assert tyre.hev_mu(slip, a, b, c) > 0.0
    assert tyre.hev_mu(-slip, a, b, c) == -tyre.hev_mu(slip, a, b, c)
