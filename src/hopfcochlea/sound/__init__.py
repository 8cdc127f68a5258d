"""Sound through the model: calibrated waveforms and stimuli (``waveform``), audio files read in blocks
(``audio``), the analytic input and the streaming engine with ``Stream`` and ``run`` (``listen``), whole files
streamed to disk (``streaming``) and cochleagrams (``cochleagram``)."""
