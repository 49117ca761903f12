"""Readers and writers for multi-object-tracking data: MOTChallenge, VisDrone2019-MOT and UAVDT.

Plain Python + numpy. Every reader returns a :class:`Tracks` subclass (parallel numpy arrays, one row per
line, frames 1-based as in the files, boxes ``xywh`` = left, top, width, height in pixels), raises
:class:`DataFormatError` (a ``ValueError``) naming file, line and expected columns on a malformed line, and
``FileNotFoundError`` naming the path for a missing file. Every writer produces a file its reader reads back
to the same arrays (boxes rounded to 0.01 px). Accepted syntax: :mod:`tracking_rl.data.table`.

* :mod:`~tracking_rl.data.mot`: ``gt.txt``, ``det.txt``, tracker results, ``seqinfo.ini``;
* :mod:`~tracking_rl.data.visdrone`: annotations/results, category table, ignored-region rules;
* :mod:`~tracking_rl.data.uavdt`: ``_gt_whole.txt``, ``_gt_ignore.txt``, ``_attr.txt``, "cars only";
* :mod:`~tracking_rl.data.regions`: the ">= 50 % inside an ignored region" geometry.
"""

from tracking_rl.data.errors import DataFormatError
from tracking_rl.data.mot import (
    MOTSequence,
    MOTTracks,
    SeqInfo,
    read_mot_det,
    read_mot_gt,
    read_mot_results,
    read_mot_sequence,
    read_seqinfo,
    write_mot_det,
    write_mot_gt,
    write_mot_results,
    write_seqinfo,
)
from tracking_rl.data.regions import DROP_THRESHOLD, covered_fraction, in_regions
from tracking_rl.data.table import MISSING
from tracking_rl.data.tracks import Tracks
from tracking_rl.data.uavdt import (
    UAVDTSequence,
    UAVDTTracks,
    read_uavdt_attributes,
    read_uavdt_gt,
    read_uavdt_ignore,
    read_uavdt_sequence,
    write_uavdt_attributes,
    write_uavdt_gt,
    write_uavdt_ignore,
)
from tracking_rl.data.visdrone import VisDroneTracks, read_visdrone, write_visdrone

__all__ = [
    "DROP_THRESHOLD", "MISSING", "DataFormatError", "MOTSequence", "MOTTracks", "SeqInfo", "Tracks",
    "UAVDTSequence", "UAVDTTracks", "VisDroneTracks", "covered_fraction", "in_regions", "read_mot_det",
    "read_mot_gt", "read_mot_results", "read_mot_sequence", "read_seqinfo", "read_uavdt_attributes",
    "read_uavdt_gt", "read_uavdt_ignore", "read_uavdt_sequence", "read_visdrone", "write_mot_det",
    "write_mot_gt", "write_mot_results", "write_seqinfo", "write_uavdt_attributes", "write_uavdt_gt",
    "write_uavdt_ignore", "write_visdrone",
]
