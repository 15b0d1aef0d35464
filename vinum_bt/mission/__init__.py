"""Mission records built on the event stream and the leaves: the per-vine ledger and reports."""
