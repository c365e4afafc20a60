"""Conversion of recorded LeRobot datasets into the spline action space, with provenance.

``lerobot-ff convert`` (:mod:`lerobot_ff.datasets.convert`) writes the converted dataset;
:func:`read_provenance` reads back how a dataset was converted.
"""

from lerobot_ff.contracts import PROVENANCE_PATH
from lerobot_ff.datasets.provenance import read_provenance

__all__ = ["PROVENANCE_PATH", "read_provenance"]
