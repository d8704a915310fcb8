# Feature tracker hysteresis (pipescan/detect/tracker.py), in metres of path so that it holds at
# any frame spacing: each frame stands for the path travelled since the previous one.
window_m: 0.05      # the stretch of path behind the current frame in which a label must show
on_m: 0.03          # ... on frames that stand for at least this much path to open an event
off_m: 0.03         # path of consecutive straight/other frames that closes it (unknown frames are neutral)
min_confidence: 0.2 # detections below this count as unknown
