"""The studies: design, montecarlo, optimize, on one design question (question.py)."""
