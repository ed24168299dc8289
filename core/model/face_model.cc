// FaceModel (face_model.h): implementation in the next commit.
