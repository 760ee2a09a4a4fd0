"""Vehicle integration speed: single-vehicle steps and batched vehicle-steps per second."""

from __future__ import annotations

import numpy as np

from common import best_time, row

from aop.plants.vehicle import Vehicle, VehicleParams, step_states


def benchmarks(quick: bool) -> list[dict]:
    """Rows: single Vehicle.step calls per second, and vehicle-steps per second batched over 1000."""
    params = VehicleParams()
    steps = 2_000 if quick else 20_000

    def single() -> None:
        # open loop the vehicle is pitch-unstable and leaves its model's envelope within seconds
        # (VehicleDiverged), so it starts afresh every 2 s of simulated time
        vehicle = Vehicle(params)
        for k in range(steps):
            if k % 100 == 99:
                vehicle = Vehicle(params)
            vehicle.step(0.02, 0.05 * np.sin(0.01 * k))

    single_time = best_time(single, 3)
    batch = np.zeros((1000, 5))
    elevators = np.linspace(-0.1, 0.1, 1000)
    batch_steps = 200 if quick else 2000

    def batched() -> None:
        states = batch
        for _ in range(batch_steps):
            states = step_states(params, states, elevators, 0.02)

    batch_time = best_time(batched, 3)
    return [row("plants.vehicle_step", steps / single_time, "steps/s"),
            row("plants.vehicle_step_batch1000", 1000 * batch_steps / batch_time, "vehicle-steps/s",
                anchor="single-vehicle steps", anchor_value=steps / single_time)]
