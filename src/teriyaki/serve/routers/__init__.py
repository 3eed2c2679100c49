"""One APIRouter per area of the server: planning and validation, OpenAI-style completions, the live page."""
