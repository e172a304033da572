"""Figures of a comparison, laid out like the paper's (:mod:`.plots`); the tables are in sim.metrics
and commands.report. matplotlib is imported only here."""
