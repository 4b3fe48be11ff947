"""Scoring: the judder band's oscillation fit, the stability along the take-up, the columns."""
