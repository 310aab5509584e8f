"""jaxmark.attacks"""
