"""Test-wide set-up: quiet robosuite before anything imports it, and keep torch on one thread."""

from grasp_affordance.quiet import quiet_robosuite

quiet_robosuite()
