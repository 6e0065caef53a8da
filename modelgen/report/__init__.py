"""The reproduction report: the figures, each section's data and conclusions, and the page's templates."""
