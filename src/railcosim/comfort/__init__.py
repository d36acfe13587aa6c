"""Ride comfort from accelerations: Sperling's Wz, PSDs and their plots (``sperling``), EN 12299's N_MV and
ISO 2631-1 (``en12299``). Signal processing only; no model."""
