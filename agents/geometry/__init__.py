"""Pure geometry on arrays: conflict prediction, turning encounters, headings."""
