# drivers: see README.md. The facemo_drivers library target is added with its first source file.
