"""Co-simulation: the master algorithm over any FMI 2.0 CS units (``master``), its inner loop in C
(``kernel``, ``kernel.c``) and the monolithic reference, every unit's physics under one integrator
(``monolithic``, ``monolithic.c``)."""
