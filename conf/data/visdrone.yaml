# VisDrone2019-MOT: <root>/<split>/annotations/<seq>.txt and sequences/<seq>/*.jpg  (task=mot data=visdrone data.root=PATH)
# data.detections is required: a directory of <seq>.txt detections (MOTChallenge detection layout); data.classes
# null (the schema's): the five scored categories (pedestrian, car, van, truck, bus)
defaults: [/schema/data/classes_data@_here_, _self_]   # keys and defaults: tracking_rl/core/schema.py (ClassesDataConfig)
format: visdrone
train_split: VisDrone2019-MOT-train
eval_split: VisDrone2019-MOT-val
