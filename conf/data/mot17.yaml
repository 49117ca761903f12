# MOTChallenge folders: <root>/<split>/<SEQ>/{seqinfo.ini, gt/gt.txt, det/det.txt}  (task=mot data=mot17 data.root=PATH)
defaults: [/schema/data/classes_data@_here_, _self_]   # keys and defaults: tracking_rl/core/schema.py (ClassesDataConfig)
format: mot
detections: det          # det: each sequence's det/det.txt; or a directory of <seq>.txt detection files
classes: [1]             # evaluated classes (MOT17: 1 = pedestrian)
