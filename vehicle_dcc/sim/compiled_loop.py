"""The in-process engine's step loop, compiled: plant, sensors, corner laws, central law and recorder
stepped together in numba, blocks of steps per call.

What each step does is exactly the loop of vehicle_dcc.sim.engine (and so of the ROS graph), with the
same kernels, called in the same order on the same floats:

    row   = the plant's signal row of step k             (model.plant._fill_row)
    meas  = the corners' sensor readings                 (model.sensors.sense_corners)
    refs  = latency(M-PID(IMU))                          (model.sensors.imu_values, control.mpid.mpid_update;
                                                          step k applies what step k - L computed)
    u_i   = corner law i (its own readings only)         (control.cascade.force_loop_corner_step)
    record row k and the corners' commands
    advance: the delay ring, then one period of RK4     (model.plant._advance_with)
    the next step's draws and the IMU attitude drift    (model.sensors.attitude_step)

It runs the velocity-compensated corners and the passive HPS (the shipped controllers); a configuration
with a corner law that is not compiled (the stroke-servo cascade) takes engine.run_inproc's Python loop.
Why blocks: one call per block keeps Python out of the per-step path; the caller refills the sensor
draws (model.sensors) and reports progress between blocks. Compiled once, cached to disk (cache=True,
keyed on every kernel it calls: vehicle_dcc/kernel_cache.py).
"""
from __future__ import annotations

import numpy as np
from numba import njit

from ..control.cascade import (CNS_CURRENT, CNS_DISTURBANCE, CNS_FALLBACK, CNS_FAULTS, CNS_FORCE_ERROR,
                               CNS_SATURATED, CNS_SLIDING, CNS_STROKE_REFERENCE, force_loop_corner_step)
from ..control.mpid import mpid_update
from ..kernel_cache import key_on_callees
from ..model.plant import ST_HEAVE_RATE, ST_PITCH, ST_PITCH_RATE, ST_ROLL, ST_ROLL_RATE, _advance_with, _fill_row
from ..model.sensors import attitude_step, imu_values, sense_corners

MODE_HPS, MODE_DCC, MODE_MPID = 0, 1, 2
# The recorder's per-corner command columns (engine.COMMAND_FIELDS order) as corner-state indices.
_COMMAND_COLUMNS = (CNS_CURRENT, CNS_SATURATED, CNS_FALLBACK, CNS_FAULTS, CNS_FORCE_ERROR, CNS_STROKE_REFERENCE,
                    CNS_SLIDING, CNS_DISTURBANCE)
COMMAND_COLUMNS = np.array(_COMMAND_COLUMNS, dtype=np.int64)


@njit(cache=True, error_model="numpy")
def run_block(steps, start_step, mode,
              state, applied, prm, geo, tables, ramps, period, h, substeps, rates, aux, work, rated,
              delay_ring, delay_head, active, passive_offset, passive_area_sum, pressure_total, row, log_width,
              cap0, rod0, stroke0, rate0, sensor_prm, sensors_ideal, draws_now, block, block_row, attitude,
              cp, cs, fp, fs, mp, ms, latency, ref_ring, command_columns,
              data, commands, samples, imu, mpid_out, command, delayed, status):
    """``steps`` control steps from ``start_step`` in place (module docstring). ``status`` gets
    (steps done, delay head, sensor block row, 1 if every command was finite)."""
    n = geo.shape[1]
    depth = delay_ring.shape[0]
    fields = command_columns.shape[0]
    draws = draws_now
    done = 0
    ok = True
    for j in range(steps):
        k = start_step + j
        t = k * period
        _fill_row(row, t, state, rates, aux, n, active, passive_offset, passive_area_sum, pressure_total)
        if mode == MODE_HPS:
            for i in range(n):
                command[i] = 0.0
            for c in range(commands.shape[1]):
                commands[j, c] = 0.0
        else:
            sense_corners(row, n, cap0, rod0, stroke0, rate0, draws, sensor_prm, samples)
            servo = mode == MODE_MPID
            slot = 0
            if servo:
                imu_values(state[ST_PITCH], state[ST_ROLL], state[ST_PITCH_RATE], state[ST_ROLL_RATE],
                           rates[ST_HEAVE_RATE], attitude, draws, n, sensor_prm, imu)
                mpid_update(mp, ms, k, imu[0], imu[1], imu[2], imu[3], mpid_out)
                ring = latency + 1
                here = k % ring
                for i in range(n):
                    for c in range(3):
                        ref_ring[here, i, c] = mpid_out[i, c]
                slot = (k - latency) % ring
            for i in range(n):
                if servo:
                    if k >= latency:
                        rx, rv, ra = ref_ring[slot, i, 0], ref_ring[slot, i, 1], ref_ring[slot, i, 2]
                    else:
                        rx, rv, ra = 0.0, 0.0, 0.0   # control.mpid.initial_reference
                    current = force_loop_corner_step(cp[i], cs[i], fp[i], fs[i], k, samples[0, i], samples[1, i],
                                                     samples[2, i], samples[3, i], True, rx, rv, ra)
                else:
                    current = force_loop_corner_step(cp[i], cs[i], fp[i], fs[i], k, samples[0, i], samples[1, i],
                                                     samples[2, i], samples[3, i], False, 0.0, 0.0, 0.0)
                command[i] = current
                for c in range(fields):
                    commands[j, i * fields + c] = cs[i, command_columns[c]]
        for c in range(log_width):
            data[j, c] = row[c]
        use = command
        if depth > 0:
            for i in range(n):
                delayed[i] = delay_ring[delay_head, i]
                delay_ring[delay_head, i] = command[i]
            delay_head = (delay_head + 1) % depth
            use = delayed
        if not _advance_with(state, use, rated, applied, prm, geo, tables, ramps, t, h, substeps, rates, aux, work):
            ok = False
            break
        done += 1
        if not sensors_ideal:
            block_row += 1
            draws = block[block_row]
            attitude_step(attitude, draws, sensor_prm, False)
    status[0] = done
    status[1] = delay_head
    status[2] = block_row
    status[3] = 1 if ok else 0


# run_block inlines the plant, sensor, corner and central kernels of four other modules: its disk cache is
# keyed on them too, or an edit there would not reach this loop (vehicle_dcc/kernel_cache.py).
key_on_callees(run_block)


class CompiledLoop:
    """One run's compiled step loop: the plant, its corners (``CornerController`` with ``compiled``) and the
    central law (``MpidController``) or none, packed once; :meth:`run` steps blocks and leaves the plant,
    its sensor model and the controllers' states where the Python loop would have left them."""

    def __init__(self, plant, central, corner_controllers, latency_steps: int) -> None:
        self.plant = plant
        self.mode = MODE_HPS if corner_controllers is None else (MODE_MPID if central is not None else MODE_DCC)
        n = plant.corners
        self.corners = corner_controllers
        if corner_controllers is None:
            empty = np.zeros((n, 1))
            self.cp = self.cs = self.fp = self.fs = empty
        else:
            self.cp = np.stack([c.compiled_params for c in corner_controllers])
            self.cs = np.stack([c.compiled_state for c in corner_controllers])
            self.fp = np.stack([c.force_loop.params for c in corner_controllers])
            self.fs = np.stack([c.force_loop.state for c in corner_controllers])
        self.central = central
        self.mp = central.params if central is not None else np.zeros(1)
        self.ms = central.state if central is not None else np.zeros(1)
        self.latency = int(latency_steps)
        self.ref_ring = np.zeros((self.latency + 1, n, 3))
        self.samples = np.zeros((4, n))
        self.imu = np.zeros(10)
        self.mpid_out = np.zeros((n, 3))
        self.command = np.zeros(n)
        self.delayed = np.zeros(n)
        self.status = np.zeros(4, dtype=np.int64)

    @staticmethod
    def supports(central, corner_controllers) -> bool:
        """Whether this loop can run these laws: every corner the built-in cascade with its compiled kernel, and
        the central law none or the built-in M-PID (a user's law runs in the Python loop)."""
        from ..control import CornerController, MpidController  # noqa: PLC0415

        if corner_controllers is None:
            return True
        return ((central is None or type(central) is MpidController)
                and all(type(c) is CornerController and c.compiled for c in corner_controllers))

    def run(self, recorder, layout, steps: int) -> int:
        """Up to ``steps`` steps (fewer at the end of the sensor model's block of draws) into ``recorder``;
        returns the steps taken."""
        plant = self.plant
        sensors = plant.sensors
        ideal = bool(sensors.ideal)
        if not ideal:
            if sensors.block_row + 1 >= sensors.block.shape[0]:
                sensors.refill()   # the current step keeps its draws (sensors.draws)
            steps = min(steps, sensors.block.shape[0] - 1 - sensors.block_row)
        steps = min(steps, plant.total_steps - plant.step)
        if steps <= 0:
            return 0
        a = plant.compiled_arguments()
        data, commands = recorder.reserve(layout, steps)
        cap0, rod0, stroke0, rate0 = a["sensor_offsets"]
        run_block(steps, plant.step, self.mode,
                  a["state"], a["applied"], a["prm"], a["geo"], a["tables"], a["ramps"], a["period"], a["h"],
                  a["substeps"], a["rates"], a["aux"], a["work"], a["rated"], a["delay_ring"], a["delay_head"],
                  a["active"], a["passive_offset"], a["passive_area_sum"], a["pressure_total"], a["row"],
                  a["log_width"], cap0, rod0, stroke0, rate0, sensors.params_vector, ideal, sensors.draws,
                  sensors.block, sensors.block_row, sensors.attitude_error_rad,
                  self.cp, self.cs, self.fp, self.fs, self.mp, self.ms, self.latency, self.ref_ring, COMMAND_COLUMNS,
                  data, commands, self.samples, self.imu, self.mpid_out, self.command, self.delayed, self.status)
        done, head, _, ok = (int(v) for v in self.status)
        recorder.commit(done)
        plant.commit_compiled_steps(done, head)
        sensors.commit_block_draws(plant.step, done)
        if not ok:
            raise ValueError(f"a corner command was not finite at step {plant.step}")
        return done

    def finish(self) -> None:
        """The packed states back into the controller objects (their attributes as after the Python loop)."""
        if self.corners is not None:
            for i, c in enumerate(self.corners):
                c.compiled_state[:] = self.cs[i]
                c.force_loop.state[:] = self.fs[i]
                c.pull_compiled_command(int(self.cs[i, 3]))


__all__ = ["CompiledLoop", "run_block"]
