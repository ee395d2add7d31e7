"""Multibody plant models of the robot trimming cell."""
