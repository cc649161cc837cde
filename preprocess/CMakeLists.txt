# preprocess: see README.md. The facemo_preprocess library target is added with its first source file.
