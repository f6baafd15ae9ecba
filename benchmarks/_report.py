"""What the benchmark scripts share: their markdown tables."""


def md_table(headers, rows) -> list:
    """Markdown table lines from a header list and rows of cells."""
    return (["| " + " | ".join(str(h) for h in headers) + " |", "|---" * len(headers) + "|"]
            + ["| " + " | ".join(str(c) for c in row) + " |" for row in rows])
