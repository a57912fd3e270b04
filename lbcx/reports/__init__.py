"""The reporting library: the store's runs as tables, paired comparisons and intervals, the paper's claims
and published figures, the robustness sections.  The command-line entry points in :mod:`lbcx.cli` are
thin wrappers around it."""
