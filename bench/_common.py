"""Small helpers shared by the bench scripts."""
import json


def emit(out: dict, path=None) -> None:
    """Print the result as indented JSON on stdout, and write the same text to ``path`` if given."""
    text = json.dumps(out, indent=1)
    print(text)
    if path:
        path.write_text(text)
