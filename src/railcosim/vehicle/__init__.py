"""The car: its system of units (``car``), the run's settings (``settings``), the track (``track``), the
wheel-rail contact (``contact``) and profiles (``profiles``), a run and its results (``simulate``), running safety
(``safety``), the wheelset alone (``wheelset``), the ramp method (``stability``), the modes (``modes``) and the car
as SSP (``ssp``)."""
