image: aces_map.pgm
resolution: 0.1
origin: [-27.2089, -48.3313, 0]
negate: 0
occupied_thresh: 0.65
free_thresh: 0.196
mode: trinary
