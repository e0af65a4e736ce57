"""Closed-loop simulation: ``simulate``, ``Trajectory``, the closed forms of a phase, the event-driven
(hybrid) run, the unit-input clock, the batch engine and the sampled loop around the digital controller."""
