"""Drake-free foundations: the package's exceptions and strict JSON output."""
