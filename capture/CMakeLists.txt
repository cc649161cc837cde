# capture: see README.md. The facemo_capture library target is added with its first source file.
