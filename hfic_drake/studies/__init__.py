"""The studies of the reproduction: Section IV's experiments, the tuning, the force error budget,
the robustness study, the claims and their verdicts, and REPRODUCTION.md (`hfic reproduce`)."""
