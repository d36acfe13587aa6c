"""Model against measurement: measured records and the sensor map (``records``), spectra (``spectra``),
the comparison (``compare``) and its report (``report``), the recalibrated null hypothesis (``recalibrate``), the
diagnosis (``diagnose``) and records from a truth model (``synthetic``)."""
