"""The paper (Wang et al., Sensors 2019) as package data: its Tables 1–6
(``tables``, from ``data/paper_tables.csv``) and its protocols as experiment specs
(``protocols``)."""
