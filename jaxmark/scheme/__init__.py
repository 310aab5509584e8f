"""jaxmark.scheme"""
