"""Search-and-prosecute missions (thesis Ch. 4-5): search, coalition protocol, strikes."""
