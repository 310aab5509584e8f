"""jaxmark.spheroidal"""
