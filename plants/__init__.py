"""The simulated world: terrain, echo sounders, occupancy grid, vehicle, carriage and navigation."""
