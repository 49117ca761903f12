"""Drawing code in one place: annotate frames from TensorDict steps, draw track tables, write videos.

* ``draw``: primitives on RGB ``uint8`` images (boxes whose edge pixels are their coordinates, labels, masks,
  bars, legends, id colours);
* ``servo``: a frame of ``task=ibvs`` / ``task=occlusion`` from one step (:func:`servo.annotate_servo`);
* ``mot``: a frame of ``task=mot`` (tracks by id and state, the decision, ground truth, errors) and a track table;
* ``video``: browser-playable WebM (VP8) files, written atomically and byte-stable;
* ``episodes``: an evaluation rollout's episodes as annotated videos.
"""
