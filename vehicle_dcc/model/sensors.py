"""What the truck's sensors make of the true signals: noise, ADC quantisation, no rate output, IMU drift.

This module owns the sensor models of ``config.sensors`` (docs/physics.md "Hardware imperfections"); the
plant (vehicle_dcc.model.plant) applies them to the samples it hands the corners and the M-PID node, and
keeps the true values in its record. No ROS here.

Determinism: one ``numpy.random.Generator`` (PCG64, seeded with ``sensors.seed``) per plant, and exactly
one set of draws per control step, taken when the plant reaches the step (``draw``), whether or not
anybody reads the sensors. So the in-process engine and the ROS lockstep graph, which read the sensors in
different orders and numbers of times, see the very same samples bit for bit.

How the draws are taken (speed, not semantics): the generator fills a block of ``DRAW_BLOCK_STEPS`` (1024) steps'
draws in one vectorised call, and step k reads its row of the block. The normals of one call of size
(B, m) are the same stream, in the same order, as B calls of size m (the generator draws element by
element; ``test/model/test_sensor_kernel.py`` checks it), so step k's draws are what one call per step
gave. The arithmetic (noise, ADC, the attitude drift, the IMU's body-axis signals) runs in numba
(``cache=True``), on the same operations in the same order as the numpy code it replaced, without fastmath:
the samples are the same floats.

* Pressure transducers: white noise of RMS ``pressure_noise_pa``, then a ``pressure_adc_bits`` ADC over
  [0, pressure_full_scale_pa] (a reading is the nearest count, clipped to the range).
* Stroke sensor: white noise ``stroke_noise_m``, then a ``stroke_adc_bits`` ADC over the actuator's
  stroke range [stroke_min_m, stroke_max_m].
* Stroke rate: with ``stroke_rate_output`` false the plant sends 0.0 in the rate field: there is no rate
  sensor, and each corner derives its rate from its own stroke samples (vehicle_dcc.control.force_loop).
* IMU (for the centralized scheme): accelerometer and gyroscope white noise from their noise densities
  at the sample rate 1/T (RMS = density * sqrt(1 / (2 T)), the noise in the Nyquist band), and a pitch and
  roll error that drifts as a first-order Gauss-Markov process of RMS ``imu_attitude_error_rad`` and
  correlation time ``imu_attitude_correlation_s`` (an aided attitude filter's slowly wandering error),
  started from its stationary distribution.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..params import ProjectConfig

# Order of one step's standard-normal draws: pressures (2n), strokes (n), accel (3), gyro (3), attitude (2).
_IMU_DRAWS = 3 + 3 + 2
DRAW_BLOCK_STEPS = 1024   # steps of draws taken from the generator in one call

# --- Named indices into the sensor parameter vector (SensorModel.params_vector) --------------------
SNS_IDEAL = 0             # 1.0: the samples are the true signals
SNS_RATE_OUTPUT = 1       # 1.0: the stroke sensor has a rate output
SNS_PRESSURE_SIGMA = 2
SNS_PRESSURE_LSB = 3      # 0.0: not quantised
SNS_PRESSURE_HIGH = 4
SNS_PRESSURE_TOP = 5      # the highest count, round(high / lsb)
SNS_STROKE_SIGMA = 6
SNS_STROKE_LOW = 7
SNS_STROKE_LSB = 8
SNS_STROKE_TOP = 9
SNS_ACCEL_SIGMA = 10
SNS_GYRO_SIGMA = 11
SNS_ATTITUDE_SIGMA = 12
SNS_ATTITUDE_DECAY = 13
SNS_ATTITUDE_GAIN = 14    # sqrt(1 - decay^2)
SNS_IMU_NOISY = 15        # 1.0: the IMU adds noise (any of its three densities > 0)
SNS_COUNT = 16

# Rows of the corner samples array (4, n): what corner_samples returns as four lists.
SAMPLE_CAP, SAMPLE_ROD, SAMPLE_STROKE, SAMPLE_RATE = 0, 1, 2, 3
# The IMU values vector: orientation (x, y, z, w), angular velocity (3), linear acceleration (3).
IMU_VALUES = 10


@njit(cache=True, error_model="numpy")
def _quantise(value, low, lsb, top):
    """The nearest ADC count of ``value`` over [low, low + top lsb], clipped (NaN stays NaN); lsb 0: as is."""
    if lsb <= 0.0:
        return value
    count = np.floor((value - low) / lsb + 0.5)
    if count < 0.0:
        count = 0.0
    elif count > top:
        count = top
    return low + count * lsb


@njit(cache=True, error_model="numpy")
def sense_corners(row, n, cap0, rod0, stroke0, rate0, draws, prm, out):
    """The corners' sensor readings of one step into ``out`` (4, n) from the true values in ``row``
    (blocks of n starting at cap0, rod0, stroke0, rate0) and this step's ``draws``."""
    ideal = prm[SNS_IDEAL] > 0.5
    rate_output = prm[SNS_RATE_OUTPUT] > 0.5
    p_sigma = prm[SNS_PRESSURE_SIGMA]
    p_lsb = prm[SNS_PRESSURE_LSB]
    p_top = prm[SNS_PRESSURE_TOP]
    s_sigma = prm[SNS_STROKE_SIGMA]
    s_low = prm[SNS_STROKE_LOW]
    s_lsb = prm[SNS_STROKE_LSB]
    s_top = prm[SNS_STROKE_TOP]
    for i in range(n):
        cap = row[cap0 + i]
        rod = row[rod0 + i]
        stroke = row[stroke0 + i]
        if not ideal:
            cap = _quantise(cap + p_sigma * draws[i], 0.0, p_lsb, p_top)
            rod = _quantise(rod + p_sigma * draws[n + i], 0.0, p_lsb, p_top)
            stroke = _quantise(stroke + s_sigma * draws[2 * n + i], s_low, s_lsb, s_top)
        out[SAMPLE_CAP, i] = cap
        out[SAMPLE_ROD, i] = rod
        out[SAMPLE_STROKE, i] = stroke
        out[SAMPLE_RATE, i] = row[rate0 + i] if rate_output else 0.0


@njit(cache=True, error_model="numpy")
def attitude_step(attitude, draws, prm, first):
    """The attitude filter's (pitch, roll) error at a new step, in place: the Gauss-Markov drift driven by
    this step's last two draws (its stationary distribution at the first step)."""
    m = draws.shape[0]
    sigma = prm[SNS_ATTITUDE_SIGMA]
    decay = prm[SNS_ATTITUDE_DECAY]
    gain = prm[SNS_ATTITUDE_GAIN]
    for j in range(2):
        fresh = draws[m - 2 + j] * sigma
        if first:
            attitude[j] = fresh
        else:
            attitude[j] = decay * attitude[j] + gain * fresh


@njit(cache=True, error_model="numpy")
def quaternion_from_pitch_roll(pitch_rad, roll_rad):
    """vehicle_dcc.signals.quaternion_from_pitch_roll, compiled (the same operations): (x, y, z, w)."""
    ry = -pitch_rad
    cr, sr = math.cos(roll_rad / 2.0), math.sin(roll_rad / 2.0)
    cp, sp = math.cos(ry / 2.0), math.sin(ry / 2.0)
    return cp * sr, sp * cr, -sp * sr, cp * cr


@njit(cache=True, error_model="numpy")
def imu_values(pitch, roll, pitch_rate, roll_rate, heave_accel, attitude, draws, n, prm, out):
    """The body IMU of one step into ``out`` (IMU_VALUES): orientation xyzw, angular velocity, linear
    acceleration without gravity, noise included when the IMU is noisy (Plant.imu_sample has the axes)."""
    ry = -pitch
    omega0 = roll_rate
    omega1 = -pitch_rate * math.cos(roll)
    omega2 = pitch_rate * math.sin(roll)
    cy_, sy_ = math.cos(ry), math.sin(ry)
    cr, sr = math.cos(roll), math.sin(roll)
    ax = -sy_ * heave_accel
    ay = cy_ * sr * heave_accel
    az = cy_ * cr * heave_accel
    if prm[SNS_IMU_NOISY] > 0.5:
        n3 = 3 * n
        gyro_sigma = prm[SNS_GYRO_SIGMA]
        accel_sigma = prm[SNS_ACCEL_SIGMA]
        pitch += attitude[0]
        roll += attitude[1]
        omega0 = omega0 + gyro_sigma * draws[n3 + 3]
        omega1 = omega1 + gyro_sigma * draws[n3 + 4]
        omega2 = omega2 + gyro_sigma * draws[n3 + 5]
        ax = ax + accel_sigma * draws[n3]
        ay = ay + accel_sigma * draws[n3 + 1]
        az = az + accel_sigma * draws[n3 + 2]
    qx, qy, qz, qw = quaternion_from_pitch_roll(pitch, roll)
    out[0] = qx
    out[1] = qy
    out[2] = qz
    out[3] = qw
    out[4] = omega0
    out[5] = omega1
    out[6] = omega2
    out[7] = ax
    out[8] = ay
    out[9] = az


class SensorModel:
    """The sensor front ends of one plant with ``corners`` corners (see the module docstring)."""

    def __init__(self, config: ProjectConfig, corners: int) -> None:
        sensors, actuator = config.sensors, config.actuator
        self.params = sensors
        self.corners = corners
        self.ideal = sensors.ideal
        self.rate_output = sensors.stroke_rate_output
        prm = np.zeros(SNS_COUNT)
        prm[SNS_IDEAL] = 1.0 if self.ideal else 0.0
        prm[SNS_RATE_OUTPUT] = 1.0 if self.rate_output else 0.0
        prm[SNS_PRESSURE_SIGMA] = sensors.pressure_noise_pa
        pressure_lsb = (sensors.pressure_full_scale_pa / 2 ** sensors.pressure_adc_bits
                        if sensors.pressure_adc_bits else 0.0)
        prm[SNS_PRESSURE_LSB] = pressure_lsb
        prm[SNS_PRESSURE_HIGH] = sensors.pressure_full_scale_pa
        prm[SNS_PRESSURE_TOP] = round(sensors.pressure_full_scale_pa / pressure_lsb) if pressure_lsb > 0.0 else 0.0
        prm[SNS_STROKE_SIGMA] = sensors.stroke_noise_m
        prm[SNS_STROKE_LOW] = actuator.stroke_min_m
        stroke_lsb = ((actuator.stroke_max_m - actuator.stroke_min_m) / 2 ** sensors.stroke_adc_bits
                      if sensors.stroke_adc_bits else 0.0)
        prm[SNS_STROKE_LSB] = stroke_lsb
        prm[SNS_STROKE_TOP] = (round((actuator.stroke_max_m - actuator.stroke_min_m) / stroke_lsb)
                               if stroke_lsb > 0.0 else 0.0)
        period = config.simulation.control_period_s
        nyquist = math.sqrt(1.0 / (2.0 * period))
        prm[SNS_ACCEL_SIGMA] = sensors.imu_accel_noise_density * nyquist
        prm[SNS_GYRO_SIGMA] = sensors.imu_gyro_noise_density * nyquist
        prm[SNS_ATTITUDE_SIGMA] = sensors.imu_attitude_error_rad
        decay = math.exp(-period / sensors.imu_attitude_correlation_s)
        prm[SNS_ATTITUDE_DECAY] = decay
        prm[SNS_ATTITUDE_GAIN] = math.sqrt(1.0 - decay * decay)
        prm[SNS_IMU_NOISY] = 1.0 if (sensors.imu_accel_noise_density > 0.0 or sensors.imu_gyro_noise_density > 0.0
                                     or sensors.imu_attitude_error_rad > 0.0) else 0.0
        self.params_vector = prm
        self._rng = np.random.Generator(np.random.PCG64(sensors.seed))
        self.draw_size = 3 * corners + _IMU_DRAWS
        self.block = np.zeros((DRAW_BLOCK_STEPS, self.draw_size))
        self.block_row = DRAW_BLOCK_STEPS   # the row of ``block`` the current step reads (past the end: none)
        self.draws = np.zeros(self.draw_size)   # this step's draws (a row of the block; zeros before any)
        self.attitude_error_rad = np.zeros(2)   # (pitch, roll), updated in place
        self._drawn_step = -1

    @property
    def drawn_step(self) -> int:
        return self._drawn_step

    def refill(self) -> None:
        """The next block of draws from the generator (one vectorised call)."""
        self.block = self._rng.standard_normal((DRAW_BLOCK_STEPS, self.draw_size))
        self.block_row = -1

    def draw(self, step: int) -> None:
        """The noise of control step ``step`` (called once per step, in step order, by the plant)."""
        if self.ideal or step == self._drawn_step:
            return
        first = self._drawn_step < 0
        if self.block_row + 1 >= DRAW_BLOCK_STEPS:
            self.refill()
        self.block_row += 1
        self.draws = self.block[self.block_row]
        attitude_step(self.attitude_error_rad, self.draws, self.params_vector, first)
        self._drawn_step = step

    def commit_block_draws(self, step: int, rows: int) -> None:
        """Bookkeeping after a compiled loop took ``rows`` more rows of the block itself (attitude included),
        the last for ``step`` (vehicle_dcc.sim.engine's compiled loop)."""
        if self.ideal or rows == 0:
            return
        self.block_row += rows
        self.draws = self.block[self.block_row]
        self._drawn_step = step

    def corner_samples_array(self, row: np.ndarray, cap0: int, rod0: int, stroke0: int, rate0: int,
                             out: np.ndarray) -> np.ndarray:
        """The four sensor rows (4, n) of this step into ``out``, from the true values laid out in ``row``."""
        sense_corners(row, self.corners, cap0, rod0, stroke0, rate0, self.draws, self.params_vector, out)
        return out

    def corner_samples(self, cap: list[float], rod: list[float], stroke: list[float],
                       rate: list[float]) -> tuple[list[float], list[float], list[float], list[float]]:
        """The four sensor lists of this step as the corners read them, from the true ones."""
        n = self.corners
        row = np.concatenate((np.asarray(cap, dtype=np.float64), np.asarray(rod, dtype=np.float64),
                              np.asarray(stroke, dtype=np.float64), np.asarray(rate, dtype=np.float64)))
        out = self.corner_samples_array(row, 0, n, 2 * n, 3 * n, np.empty((4, n)))
        cap_s, rod_s, stroke_s, rate_s = out.tolist()
        return cap_s, rod_s, stroke_s, rate_s

    def imu_noise(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(attitude error (pitch, roll) [rad], gyro noise (3,) [rad/s], accel noise (3,) [m/s^2]) of this step."""
        n3 = 3 * self.corners
        d = self.draws
        prm = self.params_vector
        return (self.attitude_error_rad, prm[SNS_GYRO_SIGMA] * d[n3 + 3:n3 + 6], prm[SNS_ACCEL_SIGMA] * d[n3:n3 + 3])


__all__ = ["SensorModel", "imu_values", "sense_corners"]
