"""FMI 2.0 tooling: build a unit from its modelDescription and C sources (``build``), validate an FMU
(``validate``), load and call one (``units``), check a swapped unit's interface (``interface``), document the units
(``unitdoc``)."""
