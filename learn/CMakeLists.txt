# learn: see README.md. The facemo_learn library target is added with its first source file.
