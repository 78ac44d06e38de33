"""Fast paths: computations of the plain code rewritten by hand for CPU speed.

Each computes what a plain version elsewhere in the package computes, is pinned to it by a test (to float
rounding), and stays only while ``grasp-affordance bench`` shows it faster. Read the plain version first.
"""
