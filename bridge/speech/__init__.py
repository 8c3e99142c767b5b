"""Speech I/O for ``chat --speech``: microphone or WAV in, VAD, pocketsphinx ASR, espeak-ng out.

Typical use (the io node)::

    grammar = Grammar.from_nlu(Path("corpora/nlu/nlu.yml"), known_labels)
    recognizer = SpeechRecognizer(grammar)
    with MicrophoneSource() as mic:          # or WavSource("said.wav") in tests
        for heard in transcripts(recognizer, mic):
            publish SpeechIn(text=heard.text, source="asr", confidence=heard.confidence)

See docs/SPEECH.md for the design and the measured accuracy.
"""
