"""The paper's user study (Sec. 6) as scenes: a simulated arm carries the spoon across the
table; the food's hold, spills and damage, Kiri-Spoon against a rigid spoon."""
