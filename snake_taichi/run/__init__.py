"""Runs: a :class:`~snake_taichi.physics.model.Simulation` with writers on schedules.

``runner`` is the run loop with its checks and signals; ``writers`` the run folder,
CSV and JSON; ``checkpoint`` exact restarts; ``swim`` the swimmer's metrics;
``validation`` the probes compared with published data; ``convergence`` the
``validate`` command; ``export`` PLY files for ParaView.
"""
