"""Vehicle profiles (TOML, every value with its source): the built-in cf20 and cf21, a user's own file."""
