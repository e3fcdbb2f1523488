"""The source paper's parametric studies: direct shear on soils that differ only in roundness,
in sphericity or in gradation (Table 1 of the paper), run as one resumable command.

``run`` (running the tests, the study's status), ``report`` (summary, trends, report.md),
``figures`` (the paper's figures) and ``layout`` (the study folder). The soils themselves are in
``clumpcore.soils``."""
from ..soils import PAPER_SOILS, SOIL_TABLE, STUDIES
from .figures import copy_figures, plot_study
from .report import summarize, trends, write_report
from .run import run_study, study_status

__all__ = ["PAPER_SOILS", "SOIL_TABLE", "STUDIES", "run_study", "study_status", "summarize", "trends",
           "write_report", "plot_study", "copy_figures"]
