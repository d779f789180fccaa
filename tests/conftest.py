"""Test-session settings: the process-wide ones that ``rwalk`` itself applies."""

from rwalk_drake.common.runtime import configure_process

# The package's import has no side effects; the tests run under the same
# settings as the command line (one BLAS thread, Drake's half-space warning off).
configure_process()
