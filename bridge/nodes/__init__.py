"""One node per component; bridge.service builds them by name."""
