# VisDrone2019-MOT: <root>/<split>/annotations/<seq>.txt and sequences/<seq>/*.jpg  (task=mot data=visdrone data.root=PATH)
defaults: [/schema/data/classes_data@_here_, _self_]   # keys and defaults: tracking_rl/core/schema.py (ClassesDataConfig)
format: visdrone
root: null
train_split: VisDrone2019-MOT-train
eval_split: VisDrone2019-MOT-val
sequences: null
detections: null         # required: a directory of <seq>.txt detections (MOTChallenge detection layout)
classes: null            # null: the five scored categories (pedestrian, car, van, truck, bus)
image_size: null         # [W, H] when the frames are not on disk
