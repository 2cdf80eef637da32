"""Reporting: GN counts (``tally``), intervals (``stats``), tables beside the paper's
(``report``), the summary (``summary``) and figures (``figures``)."""
