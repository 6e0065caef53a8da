"""The numbers the 1988 thesis prints (Appendices A-C, Tables 3.1-6.6, stated values), exactly as printed.

Reference data only: where the thesis is wrong, the entry is kept as printed and the mistake described
in a note. Nothing here may be used inside a computation; compare against it instead.
"""

from .appendices import APPENDIX_A, K_E, K_R_14, K_R_18, NOTES, PRINTED, PrintedMatrix
from .tables import QUANTITIES, STATED, TABLES

__all__ = ["APPENDIX_A", "PrintedMatrix", "PRINTED", "K_R_18", "K_R_14", "K_E", "TABLES", "QUANTITIES", "STATED",
           "NOTES"]
