"""Reports for people: the paper reproduction (figures and tables)."""
