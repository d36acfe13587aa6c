"""Plumbing every layer uses: where the files are (``paths``), result folders written whole or not at all
(``results``), quantities with units (``quantities``), the supervisor of a command's child process (``supervise``),
the plotting worker (``plots``), the package's logger and the command's output of its messages (``log``) and the
package's version (``version``). Imports nothing else of railcosim."""

from railcosim.common import log as _log  # noqa: F401  the package logger's NullHandler, before any module logs
