"""Tables as text for the study pages."""
from __future__ import annotations

import numpy as np
import pandas as pd


def markdown(frame: pd.DataFrame, columns=None) -> str:
    """A table as GitHub Markdown: errors and estimates in 3 digits, orders in 2 decimals."""
    columns = list(frame.columns) if columns is None else columns

    def cell(c, v):
        if isinstance(v, (bool, np.bool_)) or isinstance(v, str):
            return str(v)
        if pd.isna(v):
            return ""
        if c.startswith("order"):
            return f"{v:.2f}"
        if c.startswith(("err", "estimate", "smallest", "paper_err")):
            return f"{v:.2e}"
        return f"{v:d}" if isinstance(v, (int, np.integer)) else f"{v:.3g}"

    lines = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    lines += ["| " + " | ".join(cell(c, row[c]) for c in columns) + " |" for _, row in frame.iterrows()]
    return "\n".join(lines) + "\n"
