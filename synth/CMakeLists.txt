# synth: see README.md. The facemo_synth library target is added with its first source file.
