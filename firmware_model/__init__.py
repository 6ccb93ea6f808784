"""Cycle-stepped model of the Kiri-Spoon board firmware and the plant it drives."""
