"""jaxmark.mesh"""
