"""What the truck's sensors make of the true signals: noise, ADC quantisation, no rate output, IMU drift.

This module owns the sensor models of ``config.sensors`` (docs/physics.md "Hardware imperfections"); the
plant (vehicle_dcc.model.plant) applies them to the samples it hands the corners and the M-PID node, and
keeps the true values in its record. No ROS here.

Determinism: one ``numpy.random.Generator`` (PCG64, seeded with ``sensors.seed``) per plant, and exactly
one draw per control step, made when the plant reaches the step (``draw``), whether or not anybody reads
the sensors. So the in-process engine and the ROS lockstep graph, which read the sensors in different
orders and numbers of times, see the very same samples bit for bit.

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

from ..params import ProjectConfig

# Order of one step's standard-normal draws: pressures (2n), strokes (n), accel (3), gyro (3), attitude (2).
_IMU_DRAWS = 3 + 3 + 2


class SensorModel:
    """The sensor front ends of one plant with ``corners`` corners (see the module docstring)."""

    def __init__(self, config: ProjectConfig, corners: int) -> None:
        sensors, actuator = config.sensors, config.actuator
        self.params = sensors
        self.corners = corners
        self.ideal = sensors.ideal
        self.rate_output = sensors.stroke_rate_output
        self._pressure_sigma = sensors.pressure_noise_pa
        self._pressure_lsb = (sensors.pressure_full_scale_pa / 2 ** sensors.pressure_adc_bits
                              if sensors.pressure_adc_bits else 0.0)
        self._pressure_high = sensors.pressure_full_scale_pa
        self._stroke_sigma = sensors.stroke_noise_m
        self._stroke_low = actuator.stroke_min_m
        self._stroke_high = actuator.stroke_max_m
        self._stroke_lsb = ((actuator.stroke_max_m - actuator.stroke_min_m) / 2 ** sensors.stroke_adc_bits
                            if sensors.stroke_adc_bits else 0.0)
        period = config.simulation.control_period_s
        nyquist = math.sqrt(1.0 / (2.0 * period))
        self._accel_sigma = sensors.imu_accel_noise_density * nyquist
        self._gyro_sigma = sensors.imu_gyro_noise_density * nyquist
        self._attitude_sigma = sensors.imu_attitude_error_rad
        self._attitude_decay = math.exp(-period / sensors.imu_attitude_correlation_s)
        self._rng = np.random.Generator(np.random.PCG64(sensors.seed))
        self._draw_size = 3 * corners + _IMU_DRAWS
        self._draws = np.zeros(self._draw_size)
        self.attitude_error_rad = np.zeros(2)   # (pitch, roll)
        self._drawn_step = -1

    def draw(self, step: int) -> None:
        """The noise of control step ``step`` (called once per step, in step order, by the plant)."""
        if self.ideal or step == self._drawn_step:
            return
        first = self._drawn_step < 0
        self._draws = self._rng.standard_normal(self._draw_size)
        attitude = self._draws[-2:] * self._attitude_sigma
        if first:
            self.attitude_error_rad = attitude        # stationary start
        else:
            decay = self._attitude_decay
            self.attitude_error_rad = decay * self.attitude_error_rad + math.sqrt(1.0 - decay * decay) * attitude
        self._drawn_step = step

    @staticmethod
    def _quantise(values: np.ndarray, low: float, high: float, lsb: float) -> np.ndarray:
        if lsb <= 0.0:
            return values
        return low + np.clip(np.floor((values - low) / lsb + 0.5), 0.0, round((high - low) / lsb)) * lsb

    def corner_samples(self, cap: list[float], rod: list[float], stroke: list[float],
                       rate: list[float]) -> tuple[list[float], list[float], list[float], list[float]]:
        """The four sensor lists of this step as the corners read them, from the true ones."""
        if self.ideal:
            return cap, rod, stroke, (rate if self.rate_output else [0.0] * self.corners)
        n = self.corners
        d = self._draws
        pressures = np.concatenate((np.asarray(cap), np.asarray(rod))) + self._pressure_sigma * d[:2 * n]
        pressures = self._quantise(pressures, 0.0, self._pressure_high, self._pressure_lsb)
        strokes = np.asarray(stroke) + self._stroke_sigma * d[2 * n:3 * n]
        strokes = self._quantise(strokes, self._stroke_low, self._stroke_high, self._stroke_lsb)
        rates = list(rate) if self.rate_output else [0.0] * n
        return pressures[:n].tolist(), pressures[n:].tolist(), strokes.tolist(), rates

    def imu_noise(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(attitude error (pitch, roll) [rad], gyro noise (3,) [rad/s], accel noise (3,) [m/s^2]) of this step."""
        n3 = 3 * self.corners
        d = self._draws
        return (self.attitude_error_rad, self._gyro_sigma * d[n3 + 3:n3 + 6], self._accel_sigma * d[n3:n3 + 3])


__all__ = ["SensorModel"]
