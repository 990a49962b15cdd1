"""The closed-loop tracking simulation: vehicle model, LOS guidance, tracking engines and metrics."""
