"""Seeing a run: rerun recordings (`aop.viz.recording`) and matplotlib figures (`aop.viz.plots`)."""
