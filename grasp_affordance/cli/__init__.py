"""(filled by its module owner)"""
