"""What the benchmark scripts share: their markdown tables and a reference of the machine's speed."""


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


def machine_reference() -> tuple:
    """Seconds of two fixed workloads (best of 3): a 3e6-step Python loop, twenty 300 x 300 matmuls.

    Much of wingopt's work is Python-level and small-array work, so the first number is the
    one to scale a table's times by when comparing runs on different days or machines (the
    shared machine's speed changes from hour to hour).
    """
    import time

    import numpy as np

    def loop():
        s = 0
        for i in range(3_000_000):
            s += i
        return s

    a = np.random.default_rng(0).random((300, 300))
    best = [np.inf, np.inf]
    for _ in range(3):
        c = time.perf_counter()
        loop()
        best[0] = min(best[0], time.perf_counter() - c)
        c = time.perf_counter()
        for _ in range(20):
            a @ a
        best[1] = min(best[1], time.perf_counter() - c)
    return tuple(best)
