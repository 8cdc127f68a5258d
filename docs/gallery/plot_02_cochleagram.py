"""
A cochleagram of a sound
========================

A 1 kHz tone burst (50 dB SPL) over pink noise (40 dB SPL) through 60 Greenwood channels (20 Hz - 6 kHz as six
interleaved chains): the envelope at every place over time (``hopfcochlea.run``).
"""

import hopfcochlea as hc
from hopfcochlea.sound import cochleagram

fs = 16000
noise = hc.Waveform.noise(40, 0.3, fs, color="pink")
sound = noise + hc.Waveform.tone(1000, 50, 0.15, fs)  # the shorter is padded with silence
cochlea = hc.Cochlea.greenwood(60, 20, 6000, chains=6)
heard = hc.run(cochlea, sound)
fig = cochleagram.plot(heard, sound, title="pink noise at 40 dB SPL, a 1 kHz burst at 50 dB SPL")
