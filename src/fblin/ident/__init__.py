"""Data-driven modelling: multisines, nonlinear distortion analysis, BLA, subspace and
nonlinear state-space identification (Floren et al. §3.2, §4.1-4.2; Pintelon & Schoukens)."""
