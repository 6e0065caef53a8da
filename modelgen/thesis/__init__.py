"""The 1988 thesis as the generator's first user: its transcription, the cross-check, vehicles 1-8, the study, the road fit, the sweeps and the hydraulic comparison."""
