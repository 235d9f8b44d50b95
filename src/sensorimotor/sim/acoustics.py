"""How the simulated world sounds: modal, contact and radiation parameters per material.

The audio synthesiser (:mod:`sensorimotor.sim.audio`) is a modal synthesiser in the spirit of
van den Doel, Kry & Pai, "FoleyAutomatic: physically-based sound effects for interactive
simulation and animation" (SIGGRAPH 2001): a struck body rings in a few damped modes whose
frequencies scale with its size and material, and whose excitation is shaped by how long the
contact lasts. This module holds the numbers and the small physical formulas; the numbers are
order-of-magnitude values for household objects, chosen so that the classic cues hold (metal
rings long and high, wood knocks, plastic clicks dull, foam and fabric only thud), not
engineering data.

Units are SI throughout: Hz, s, m, kg, Pa, N.

Modal frequencies
    A thin-walled body of characteristic size L (its larger dimension) has a fundamental
    ``f1 = c / L``. For a plate or shell of thickness h, ``f ~ c_L h / L^2``; household
    objects have walls roughly in proportion to their size (h ~ L / 30), which leaves
    ``f1 ~ 0.03 c_L / L`` with c_L the material's longitudinal wave speed (steel and aluminium
    ~5000 m/s, glass ~5500, porcelain ~6000 but thicker walls, wood along the grain ~3500,
    polypropylene / PET ~2000, board and paper ~1000-1500, rubber and foam far less). Hence the
    ``modal_constant`` column below (Hz * m): a 0.1 m can rings at ~1.5 kHz, a 0.1 m wooden
    block at ~1 kHz, a 0.2 m plastic bottle at ~300 Hz, a foam ball only at ~200 Hz.
Mode ratios
    Higher modes follow the body's shape: a cup, can or bottle is a ring/shell (bending modes
    n = 2, 3, ... of a ring, ``f_n ~ n (n^2 - 1) / sqrt(n^2 + 1)``); a block or stick a free-free
    bar (Euler-Bernoulli: 1, 2.756, 5.404, 8.933, ...); a box wall a free plate (close, dense
    ratios); soft bodies only a few smeared low modes.
Damping
    Each mode decays as ``exp(-pi f eta t)`` with the material's loss factor eta (typical
    values, e.g. Cremer, Heckl & Petersson, "Structure-borne sound", table of loss factors;
    raised where radiation and support losses dominate small objects): metals and glass
    ~1e-3 (rings for about a second), ceramic a few 1e-3, wood ~1e-2, plastics 2e-2 to 5e-2,
    board and paper ~0.05-0.1, rubber ~0.1-0.2, foam and fabric ~0.3-0.5 (no ringing at all).
Contact time
    An impact is a force pulse of Hertzian duration
    ``tau = 2.87 (m*^2 / (R* E*^2 v))^(1/5)`` (Johnson, "Contact mechanics", sec. 11.4) with
    the effective mass, radius and contact modulus of the pair; a raised-cosine pulse of that
    length has a spectrum that falls off above ~1/tau, so hard pairs (steel on wood, ~0.1 ms)
    excite every mode while soft ones (foam, ~10 ms) excite only the lowest hundred Hz. The
    ``contact_modulus`` column is an *effective* local modulus: thin-walled plastic, board and
    paper objects yield locally far more than their bulk material would.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from sensorimotor.errors import InvalidOptionError
from sensorimotor.sim.events import MATERIALS

#: Air density (kg/m^3) and speed of sound (m/s) at room temperature.
AIR_DENSITY = 1.2
SPEED_OF_SOUND = 343.0

#: Distance from the sound sources (object, table, arm) to the microphone, m; all source
#: pressures are computed at :data:`REFERENCE_DISTANCE` and scaled by 1/r to this distance.
MIC_DISTANCE = 0.6
REFERENCE_DISTANCE = 1.0

#: Sound pressure (Pa) that maps to int16 full scale: a mic/preamp gain with 0 dBFS at
#: ~110 dB SPL, so a hard 10 cm drop of a metal can (~100 dB SPL peak at the mic) stays below
#: clipping while the room's background is still a few LSB.
FULL_SCALE_PA = 6.3

#: Room background at the mic: pinkish noise of ~37 dB SPL (a quiet lab with ventilation),
#: and a faint mains hum (fundamental and two harmonics) from the lab's equipment.
ROOM_NOISE_PA = 0.0014
MAINS_HZ = 50.0
MAINS_PA = (0.00025, 0.00015, 0.00008)

#: Fraction of an impact's impulse that ends up in vibration of each body's modes (the rest
#: is rigid-body rebound). Calibrated so a 1.4 m/s (10 cm) drop of a 0.1 kg, 0.12 m metal can
#: on the table peaks around 100 dB SPL at the mic.
VIBRATION_FRACTION = 0.005

#: Modal mass of a body's modes as a fraction of its mass (the classic M/4 of a plate's or a
#: beam's modes with the strike point near an antinode).
MODAL_MASS_FRACTION = 0.25

#: Radius of curvature (m) where household objects meet: rims, edges and corners of a few mm,
#: not the body's overall size (a ball or a piece smaller than this uses its own radius).
#: It sets the Hertzian contact time together with the bodies' masses and moduli.
CONTACT_RADIUS = 0.005

#: Most mass (kg) that takes part in the contact itself: during a sub-millisecond contact a
#: bending wave only crosses a few cm of a wall, so a heavy mug's rim stops like a light one's
#: (the impulse still carries the whole mass). Without the cap, heavy objects would have
#: contact times of ~1 ms and no high modes at all.
CONTACT_MASS = 0.05

#: Largest approach speed (m/s) that still counts; faster would be a simulation glitch.
MAX_IMPACT_SPEED = 6.0

#: Shortest effective length of the rigid-body "thud" pulse (s). The near-field formula for the
#: pressure of a decelerating body holds only at low frequencies (ka < 1); shorter pulses would
#: spread their energy where it no longer applies, so they are smeared to this length.
MIN_THUD_PULSE = 0.001

#: Friction noise: fraction of the friction power (mu * N * v) radiated as sound for a
#: reference pair (calibrated so that pushing a 0.3 kg object at 0.1 m/s gives ~50 dB SPL).
FRICTION_EFFICIENCY = 3e-6
#: Slip speed (m/s) at which a pair's roughness spectrum peaks at its ``roughness_hz``; faster
#: slip hits the asperities more often, which moves the spectrum up as sqrt(v / v_ref).
FRICTION_REFERENCE_SPEED = 0.1

#: Mode frequency ratios and weights of the body shapes the catalogue uses (see the module
#: docstring). Weights are the modal participation at a typical strike point (falling as ~1/k
#: or, for thin shells, slower).
MODE_SHAPES: MappingProxyType[str, tuple[tuple[float, ...], tuple[float, ...]]] = MappingProxyType(
    {
        # Thin shells radiate their higher bending modes well: the weights fall slowly.
        "ring": ((1.0, 2.828, 5.423, 8.771, 12.87, 17.74), (1.0, 0.6, 0.45, 0.35, 0.3, 0.25)),
        "bar": ((1.0, 2.756, 5.404, 8.933, 13.34), (1.0, 0.6, 0.4, 0.3, 0.2)),
        # A free square plate (Leissa, "Vibration of plates", NASA SP-160): dense, inharmonic.
        "plate": ((1.0, 1.46, 1.80, 2.58, 4.54, 4.73), (1.0, 0.7, 0.6, 0.45, 0.3, 0.3)),
        "soft": ((1.0, 1.7, 2.6), (1.0, 0.5, 0.3)),
        # A simply supported 1.5 : 1 rectangular table top: f_mn ~ (m / 1.5)^2 + n^2.
        "table": (
            (1.0, 1.923, 3.077, 3.462, 4.0, 5.538, 5.615, 6.538, 7.46, 7.69),
            (1.0, 0.8, 0.7, 0.6, 0.55, 0.5, 0.45, 0.4, 0.35, 0.3),
        ),
    }
)


@dataclass(frozen=True)
class MaterialAcoustics:
    """What a body of one material sounds like.

    Attributes
    ----------
    modal_constant : float
        ``c`` in Hz * m: the fundamental of a body of size L is ``c / L``.
    shape : str
        Key of :data:`MODE_SHAPES`: the series of mode ratios and weights.
    loss_factor : float
        Damping loss factor eta: mode k decays as ``exp(-pi f_k eta t)``.
    contact_modulus : float
        Effective contact (Young's) modulus in Pa for the Hertzian contact time.
    restitution : float
        Coefficient of restitution against a hard surface, 0..1.
    radiation : float
        Radiation efficiency relative to a stiff shell of metal, glass or ceramic: thin
        plastic, board and paper walls have their coincidence frequency far above the audio
        band and radiate their bending modes poorly; porous foam and fabric vibrate without
        pushing much air.
    friction : float
        Sliding friction coefficient.
    roughness_hz : float
        Where the friction noise of this surface peaks at the reference slip speed, Hz
        (asperity hits per second ~ v / asperity spacing: fine, hard surfaces hiss high).
    friction_noise : float
        How noisy sliding on this surface is relative to the reference pair (rough board
        and paper rustle; glass, rubber and foam hardly). A pair is as quiet as its quieter
        surface: hard asperities ploughing through foam or rubber are damped by it.
    modal_coloring : float
        Fraction 0..1 of the friction noise power that is filtered through the body's
        modes (a scraped can sings; scraped foam does not).
    """

    modal_constant: float
    shape: str
    loss_factor: float
    contact_modulus: float
    restitution: float
    radiation: float
    friction: float
    roughness_hz: float
    friction_noise: float
    modal_coloring: float

    @property
    def mode_ratios(self) -> tuple[float, ...]:
        """Frequencies of the modes relative to the fundamental."""
        return MODE_SHAPES[self.shape][0]

    @property
    def mode_weights(self) -> tuple[float, ...]:
        """Relative participation of each mode."""
        return MODE_SHAPES[self.shape][1]


_ACOUSTICS: dict[str, MaterialAcoustics] = {
    # Aluminium / steel shells: E 70-200 GPa; eta ~1e-4 for the bulk metal, ~2e-3 once the
    # object stands on a table and radiates.
    "metal": MaterialAcoustics(
        modal_constant=150.0, shape="ring", loss_factor=0.002, contact_modulus=70e9,
        restitution=0.6, radiation=1.0,
        friction=0.30, roughness_hz=4000.0, friction_noise=1.0, modal_coloring=0.6,
    ),
    # Soda-lime glass: E ~70 GPa, eta ~1e-3..2e-3; smooth, so it hardly hisses when slid.
    "glass": MaterialAcoustics(
        modal_constant=130.0, shape="ring", loss_factor=0.002, contact_modulus=70e9,
        restitution=0.6, radiation=1.0,
        friction=0.25, roughness_hz=3500.0, friction_noise=0.6, modal_coloring=0.6,
    ),
    # Porcelain / stoneware: E ~70-100 GPa, thick walls (higher pitch), eta a few 1e-3.
    "ceramic": MaterialAcoustics(
        modal_constant=180.0, shape="ring", loss_factor=0.004, contact_modulus=80e9,
        restitution=0.5, radiation=1.0,
        friction=0.30, roughness_hz=3500.0, friction_noise=0.8, modal_coloring=0.5,
    ),
    # Wood along the grain: E ~10 GPa, eta ~0.006-0.02 (Bucur, "Acoustics of wood").
    "wood": MaterialAcoustics(
        modal_constant=100.0, shape="bar", loss_factor=0.012, contact_modulus=10e9,
        restitution=0.5, radiation=1.0,
        friction=0.40, roughness_hz=2000.0, friction_noise=1.5, modal_coloring=0.3,
    ),
    # PP / PET / ABS: E 1.5-3 GPa, eta 0.02-0.05; thin walls lower the contact modulus.
    "plastic": MaterialAcoustics(
        modal_constant=60.0, shape="plate", loss_factor=0.03, contact_modulus=2e9,
        restitution=0.55, radiation=0.35,
        friction=0.35, roughness_hz=2500.0, friction_noise=1.0, modal_coloring=0.3,
    ),
    # Corrugated board: stiff in-plane, locally crushable (~50 MPa effective), eta ~0.05.
    "cardboard": MaterialAcoustics(
        modal_constant=40.0, shape="plate", loss_factor=0.06, contact_modulus=50e6,
        restitution=0.3, radiation=0.4,
        friction=0.45, roughness_hz=1500.0, friction_noise=2.0, modal_coloring=0.15,
    ),
    # Paper objects (cups, crumpled sheets): very thin, rustle when rubbed, eta ~0.1.
    "paper": MaterialAcoustics(
        modal_constant=30.0, shape="plate", loss_factor=0.1, contact_modulus=20e6,
        restitution=0.25, radiation=0.35,
        friction=0.40, roughness_hz=3000.0, friction_noise=2.5, modal_coloring=0.1,
    ),
    # Natural rubber: E 1-10 MPa, eta 0.05-0.2 (butyl up to 1).
    "rubber": MaterialAcoustics(
        modal_constant=25.0, shape="bar", loss_factor=0.15, contact_modulus=5e6,
        restitution=0.8, radiation=0.3,
        friction=0.90, roughness_hz=600.0, friction_noise=0.5, modal_coloring=0.05,
    ),
    # Polyurethane foam: E 0.1-1 MPa, eta 0.2-1; porous, an absorber rather than a radiator.
    "foam": MaterialAcoustics(
        modal_constant=15.0, shape="soft", loss_factor=0.4, contact_modulus=0.3e6,
        restitution=0.2, radiation=0.05,
        friction=0.60, roughness_hz=400.0, friction_noise=0.2, modal_coloring=0.0,
    ),
    # Stuffed fabric: softer still.
    "fabric": MaterialAcoustics(
        modal_constant=10.0, shape="soft", loss_factor=0.5, contact_modulus=0.2e6,
        restitution=0.1, radiation=0.03,
        friction=0.50, roughness_hz=800.0, friction_noise=0.3, modal_coloring=0.0,
    ),
}
assert set(_ACOUSTICS) == set(MATERIALS)

#: Read-only view of every material's acoustics, keyed by name.
ACOUSTICS = MappingProxyType(_ACOUSTICS)

#: The wooden table top: plate modes of a 25 mm panel between its legs, damped more than a
#: free wooden body (eta ~0.03: joints, legs and the floor take energy away). Its modes lie
#: below the panel's coincidence frequency (c0^2 / (1.8 c_L h) ~ 750 Hz), where a plate
#: radiates poorly: hence the low radiation efficiency.
TABLE_ACOUSTICS = MaterialAcoustics(
    modal_constant=100.0, shape="table", loss_factor=0.03, contact_modulus=10e9,
    restitution=0.5, radiation=0.3,
    friction=0.40, roughness_hz=2000.0, friction_noise=1.5, modal_coloring=0.3,
)
#: A table's modes involve only the panel near the strike point: its effective modal mass is
#: a few kg whatever the table weighs (the point mobility of a 25 mm wooden panel,
#: 1 / (8 sqrt(B m'')) ~ 3e-4 s/kg, gives the same order), and it radiates from ~0.25 m^2.
TABLE_MODAL_MASS = 1.5
TABLE_RADIATING_AREA = 0.25


@dataclass(frozen=True)
class MotorAcoustics:
    """The whine of one joint's motor and gearbox.

    Attributes
    ----------
    hz_per_rad_s : float
        Fundamental frequency per joint speed: motor speed is the gear ratio (~100) times the
        joint speed and the whine is at the electrical commutation / tooth-mesh rate, a few
        per motor revolution, so ~100-400 Hz per rad/s of joint speed.
    pa_at_1_rad_s : float
        Sound pressure amplitude of the fundamental at 1 m for a joint speed of 1 rad/s;
        it grows in proportion to speed (about +6 dB per doubling, as gear noise does).
    harmonics : tuple of float
        Amplitudes of the 2nd and 3rd harmonics relative to the fundamental.
    """

    hz_per_rad_s: float
    pa_at_1_rad_s: float
    harmonics: tuple[float, float]


#: Motors of joints 1..7: big shoulder/elbow drives whine lower and louder than the wrist's.
MOTORS = (
    MotorAcoustics(150.0, 0.004, (0.5, 0.25)),
    MotorAcoustics(160.0, 0.004, (0.5, 0.25)),
    MotorAcoustics(200.0, 0.003, (0.45, 0.2)),
    MotorAcoustics(210.0, 0.003, (0.45, 0.2)),
    MotorAcoustics(300.0, 0.002, (0.4, 0.2)),
    MotorAcoustics(320.0, 0.002, (0.4, 0.2)),
    MotorAcoustics(360.0, 0.0015, (0.4, 0.2)),
)
#: Highest motor whine fundamental (Hz) and the joint speed (rad/s) above which the level stops
#: growing: the arm's speed limits, so larger values are glitches.
MOTOR_MAX_HZ = 1000.0
MOTOR_MAX_SPEED = 3.0


def material_acoustics(material: str, role: str = "object") -> MaterialAcoustics:
    """The acoustics of a body of ``material``; the table (``role="table"``) has its own.

    Raises
    ------
    InvalidOptionError
        If ``material`` is not one of :data:`sensorimotor.sim.events.MATERIALS`.
    """
    try:
        acoustics = _ACOUSTICS[material]
    except KeyError:
        raise InvalidOptionError("material", material, MATERIALS) from None
    return TABLE_ACOUSTICS if role == "table" else acoustics


def motor_acoustics(joint: int) -> MotorAcoustics:
    """Motor of joint ``joint`` (0-based); joints past the seventh reuse the wrist motor."""
    return MOTORS[min(joint, len(MOTORS) - 1)]


def modal_modes(
    material: str, size: float, role: str = "object", *, max_hz: float = 20000.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vibration modes of a body.

    Parameters
    ----------
    material : str
        One of :data:`sensorimotor.sim.events.MATERIALS`.
    size : float
        Characteristic size in m (the larger dimension); clipped to 1 mm .. 10 m.
    role : str
        ``"table"`` selects the table top's modes; anything else the material's.
    max_hz : float
        Modes at or above this frequency (e.g. 0.45 times the sample rate) are dropped.

    Returns
    -------
    freqs : ndarray of shape (n_modes,)
        Mode frequencies in Hz (modes below 20 Hz are dropped too).
    decays : ndarray of shape (n_modes,)
        Amplitude decay rates ``pi f eta`` in 1/s.
    weights : ndarray of shape (n_modes,)
        Relative modal participation.
    """
    ac = material_acoustics(material, role)
    size = min(max(float(size), 1e-3), 10.0)
    freqs = ac.modal_constant / size * np.asarray(ac.mode_ratios)
    keep = (freqs >= 20.0) & (freqs < max_hz)
    freqs = freqs[keep]
    return freqs, math.pi * ac.loss_factor * freqs, np.asarray(ac.mode_weights)[keep]


def hertz_contact_time(
    mass: np.ndarray, radius: np.ndarray, modulus: np.ndarray, speed: np.ndarray
) -> np.ndarray:
    """Duration of an elastic (Hertzian) impact.

    ``tau = 2.87 (m^2 / (R E^2 v))^(1/5)`` for effective mass ``m``, radius ``R`` and contact
    modulus ``E`` of the pair (Johnson, "Contact mechanics", eq. 11.24); clipped to
    10 us .. 50 ms.

    Parameters
    ----------
    mass, radius, modulus, speed : ndarray of shape (n,)
        Effective mass (kg), radius (m), modulus (Pa) and normal approach speed (m/s).

    Returns
    -------
    ndarray of shape (n,)
        Contact times in s.
    """
    v = np.maximum(speed, 1e-3)
    tau = 2.87 * (mass**2 / (radius * modulus**2 * v)) ** 0.2
    return np.clip(tau, 1e-5, 0.05)


def pulse_spectrum(freqs: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Magnitude spectrum of a raised-cosine force pulse of unit impulse and length ``tau``.

    ``|F(f)| = |sinc(f tau) / (1 - (f tau)^2)|``: 1 at low frequencies, a main lobe up to
    ``2 / tau`` and side lobes falling as ``f^-3`` beyond, which is how a soft contact
    low-passes what it excites.

    Parameters
    ----------
    freqs, tau : ndarray
        Frequencies (Hz) and pulse lengths (s), broadcast together.

    Returns
    -------
    ndarray
        The broadcast magnitudes, 0..1.
    """
    x = np.asarray(freqs) * np.asarray(tau)
    den = 1.0 - x * x
    near = np.abs(den) < 1e-6
    out = np.abs(np.sinc(x) / np.where(near, 1.0, den))
    return np.where(near, 0.5, out)
