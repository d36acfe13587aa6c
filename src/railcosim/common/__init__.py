"""Plumbing every layer uses: where the files are (``paths``), result folders written whole or not at all
(``results``), quantities with units (``quantities``), the supervisor of a command's child process (``supervise``),
the plotting worker (``plots``) and the package's version (``version``). Imports nothing else of railcosim."""
