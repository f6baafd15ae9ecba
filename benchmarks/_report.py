"""What the benchmark scripts share: their markdown tables."""


def md_table(headers, rows) -> list:
    """Markdown table lines from a header list and rows of cells."""
    return ["| " + " | ".join(str(h) for h in headers) + " |", "|---" * len(headers) + "|"] + [
        "| " + " | ".join(str(c) for c in row) + " |" for row in rows
    ]


def publish(lines, path) -> str:
    """Print the report and write it to ``path`` (a markdown file); returns its text."""
    from pathlib import Path

    text = "\n".join(lines) + "\n"
    print(text)
    Path(path).write_text(text, encoding="utf-8")
    return text
