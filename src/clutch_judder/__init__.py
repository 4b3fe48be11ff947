"""clutch-judder: clutch take-up judder prediction from a lining's mu-v curve.

Physics after Centea, Rahnejat & Menday, Proc. IMechE Part D 213 (1999) 245-258.
"""

__version__ = "0.1.0"
