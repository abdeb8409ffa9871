"""Mission file tests; helpers: mission_texts (valid mission texts and key)."""
