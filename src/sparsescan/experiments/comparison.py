"""One table of the report: our value beside the published one, cell by cell (rendered as Markdown by
:mod:`~sparsescan.experiments.report_markdown`, as CSV by :mod:`~sparsescan.experiments.report_csv`, as HTML
by :mod:`~sparsescan.experiments.html_report`)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Comparison:
    image: str
    method: str
    column: str
    ours: float | None
    published: float | None
    trials: int = 0
    note: str = ""
    #: A mean or summary over the images (the "Average" rows), not one image's value.
    summary: bool = False

    @property
    def difference(self) -> float | None:
        if self.ours is None or self.published is None:
            return None
        return self.ours - self.published


@dataclass(frozen=True)
class ComparisonTable:
    """One table of the report: rows (image, method) x columns, each cell ours / published."""

    key: str  # file stem, e.g. "table3-quick_zero"
    title: str
    table: str  # the paper's table id ("III", "fig11", ...)
    unknown: str
    columns: tuple
    comparisons: tuple
    unit: str = "dB"
    digits: int = 2
    notes: tuple = ()

    def rows(self) -> list[tuple[str, str]]:
        seen = []
        for c in self.comparisons:
            if (c.image, c.method) not in seen:
                seen.append((c.image, c.method))
        return seen

    @property
    def has_published(self) -> bool:
        """Whether any cell has a paper value (else the table is our results alone)."""
        return any(c.published is not None for c in self.comparisons)

    def cell(self, image: str, method: str, column: str) -> Comparison | None:
        """The comparison at one place of the table.

        Parameters
        ----------
        image, method, column
            Its row (image and method) and column.

        Returns
        -------
        Comparison or None
            Ours, the paper's value and the difference; None where the table has no such cell.
        """
        for c in self.comparisons:
            if (c.image, c.method, c.column) == (image, method, column):
                return c
        return None

    def is_summary(self, image: str) -> bool:
        """Whether the rows of ``image`` summarise the others (an average over the images)."""
        return any(c.summary for c in self.comparisons if c.image == image)

    def laid_out(self) -> list[tuple[str, str, tuple[Comparison | None, ...]]]:
        """The table as its renderers lay it out: per row (in :meth:`rows` order) its image, its
        method and its cell in each of :attr:`columns` (None where it has none)."""
        return [(image, method, tuple(self.cell(image, method, column) for column in self.columns))
                for image, method in self.rows()]


__all__ = ["Comparison", "ComparisonTable"]
